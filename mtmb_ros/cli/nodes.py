"""The registry of runnable nodes: every module ``mtmb_ros/nodes/<name>.py`` with a top-level ``main()``.

This file is the single source of node names: ``setup.py`` loads it (by path, no package import) to make one
console script per node, and ``mtmb run`` / ``mtmb up`` use it at run time, so a new node module under
``mtmb_ros/nodes/`` appears everywhere without being listed by hand. Discovery reads the source with
``ast``: nothing is imported. Modules starting with ``_`` are skipped.
"""

import ast
import os
from typing import Dict, List

PACKAGE_DIR = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
NODES_DIR = os.path.join(PACKAGE_DIR, 'nodes')
NODES_PACKAGE = 'mtmb_ros.nodes'


def _has_main(path: str) -> bool:
    try:
        with open(path, encoding='utf-8') as f:
            tree = ast.parse(f.read(), filename=path)
    except (OSError, SyntaxError, ValueError):
        return False
    return any(isinstance(n, ast.FunctionDef) and n.name == 'main' for n in tree.body)


def discover(nodes_dir: str = NODES_DIR, package: str = NODES_PACKAGE) -> Dict[str, str]:
    """Return {node executable name: 'module.path:main'} for the node modules in nodes_dir, sorted by name."""
    found: Dict[str, str] = {}
    if not os.path.isdir(nodes_dir):
        return found
    for fname in sorted(os.listdir(nodes_dir)):
        name, ext = os.path.splitext(fname)
        if ext != '.py' or name.startswith('_') or not name.isidentifier():
            continue
        if _has_main(os.path.join(nodes_dir, fname)):
            found[name] = f'{package}.{name}:main'
    return found


def console_scripts(nodes_dir: str = NODES_DIR) -> List[str]:
    """Return the setup.py console_scripts: ``mtmb`` and one per node."""
    return ['mtmb = mtmb_ros.cli.main:main'] + [f'{n} = {ep}' for n, ep in discover(nodes_dir).items()]
