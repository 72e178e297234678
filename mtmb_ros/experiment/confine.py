"""Results confinement: every results folder lies inside one results root, unless the operator opts out.

A request names folders (``results_dir``, ``experiment.results_root``); the nodes often run as root, so a path
that resolves outside the root (``..``, an absolute path elsewhere, a symlink that leads out) is refused with a
``ValueError`` that names it. Writing elsewhere needs ``allow_outside=True`` (the optimizer's
``allow_results_outside_root`` parameter, set by whoever starts the node, never by a request).
No ROS here: plain path arithmetic, unit-tested.
"""

import os
from typing import Optional, Tuple

from mtmb_ros.params import show

IDENTITY_FILE = 'identity.json'


def _as_path(value: object, what: str) -> str:
    if not isinstance(value, str) or not value.strip():
        raise ValueError(f'{what}: expected a folder path, got {show(value)}')
    if '\0' in value:
        raise ValueError(f'{what}: a path may not contain a NUL character')
    return value


def resolve(path: str, cwd: Optional[str] = None) -> str:
    """Return the absolute path with every symlink of its existing part resolved."""
    return os.path.realpath(os.path.join(cwd or os.getcwd(), os.path.expanduser(path)))


def inside(path: str, root: str) -> bool:
    """Return True if the resolved ``path`` is ``root`` or below it (both resolved)."""
    return os.path.commonpath([path, root]) == root


def confine(path: str, root: str, what: str, allow_outside: bool = False, cwd: Optional[str] = None) -> str:
    """Return ``path`` resolved (relative to ``cwd``); ``ValueError`` if it leads outside ``root``."""
    path = resolve(_as_path(path, what), cwd)
    root = resolve(_as_path(root, 'results root'), cwd)
    if not allow_outside and not inside(path, root):
        raise ValueError(f'{what}: {path} is outside the results root {root} (relative paths, .. and symlinks '
                         f'are resolved first; the optimizer parameter allow_results_outside_root allows it)')
    return path


def results_folder(path: str, root: str, allow_outside: bool = False,
                   cwd: Optional[str] = None) -> Tuple[str, bool]:
    """Check a requested experiment folder; return (resolved path, True if it is an experiment to resume).

    It must not be the root itself, nor a file; an existing folder is resumed only if this project wrote it
    (it has ``identity.json``), any other existing folder is refused.
    """
    folder = confine(path, root, 'results_dir', allow_outside, cwd)
    if folder == resolve(root, cwd):
        raise ValueError(f'results_dir: {folder} is the results root itself; name a folder inside it')
    if os.path.lexists(folder):
        if not os.path.isdir(folder):
            raise ValueError(f'results_dir: {folder} exists and is not a folder')
        if not os.path.isfile(os.path.join(folder, IDENTITY_FILE)):
            raise ValueError(f'results_dir: {folder} exists but is not an experiment folder of mtmb_ros (no '
                             f'{IDENTITY_FILE}); only such a folder can be resumed')
        return folder, True
    parent = os.path.dirname(folder)
    while not os.path.lexists(parent):
        parent = os.path.dirname(parent)
    if not os.path.isdir(parent):
        raise ValueError(f'results_dir: {parent} (a parent of {folder}) is not a folder')
    return folder, False
