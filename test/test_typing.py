"""Few untyped mappings in ``mtmb_ros``: a value that has a shape gets a type (dataclass, TypedDict, NamedTuple).

``Dict[str, Any]`` / ``Mapping[str, Any]`` are left to what is free-form (the YAML configuration before it is
validated, algorithm and OSQP parameters, ROS parameters, service fields): at most :data:`MAX_LINES` lines.
"""

import os
import re

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
MAX_LINES = 60
UNTYPED = re.compile(r'(Dict|Mapping)\[str, Any\]')


def untyped_lines():
    """Return ['path:line: text'] of every line of the package that says Dict[str, Any] or Mapping[str, Any]."""
    found = []
    for folder, dirs, files in os.walk(os.path.join(ROOT, 'mtmb_ros')):
        dirs[:] = [d for d in dirs if d != '__pycache__']
        for f in sorted(files):
            if f.endswith('.py'):
                path = os.path.join(folder, f)
                with open(path, encoding='utf-8') as src:
                    found += [f'{os.path.relpath(path, ROOT)}:{i}: {line.strip()}'
                              for i, line in enumerate(src, 1) if UNTYPED.search(line)]
    return found


def test_the_counter_sees_both_spellings():
    assert UNTYPED.search('def f(x: Mapping[str, Any]) -> Dict[str, Any]:')
    assert not UNTYPED.search('def f(x: Mapping[str, float]) -> Dict[str, int]:')


def test_few_lines_of_the_package_are_untyped_mappings():
    lines = untyped_lines()
    assert len(lines) <= MAX_LINES, f'{len(lines)} lines of Dict/Mapping[str, Any] (at most {MAX_LINES}):\n' + \
        '\n'.join(lines)
