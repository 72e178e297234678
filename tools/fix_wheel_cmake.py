"""Point the ROS wheels' CMake exports at this venv's Python and numpy include dirs.

The ros-jazzy-* wheels were built on a manylinux host: about 20 ``*.cmake`` files under ``$VENV/share`` name
that host's ``/opt/python/cp311-cp311/include/python3.11`` and its numpy include dir, which do not exist here
and make ``rosidl_generate_interfaces`` fail. This rewrites them in place. Idempotent: a second run changes
nothing. Usage: ``python tools/fix_wheel_cmake.py [PREFIX]`` (default: ``sys.prefix``), run by the Makefile
with the venv's python.
"""

import os
import re
import sys
import sysconfig

# The build host's interpreter prefix, e.g. /opt/python/cp311-cp311 (any manylinux CPython layout).
_HOST = r'/opt/python/cp3\d+-cp3\d+t?'
_PY_INC = re.compile(_HOST + r'/include/python3\.\d+t?')
_NP_INC = re.compile(_HOST + r'/lib/python3\.\d+t?/site-packages/numpy/(?:_core|core)/include')


def include_dirs():
    """Return (python include dir, numpy include dir) of the running interpreter."""
    import numpy
    return sysconfig.get_paths()['include'], numpy.get_include()


def fix_text(text, py_inc, np_inc):
    """Return text with the build host's include dirs replaced by the given ones."""
    text = _NP_INC.sub(lambda _m: np_inc, text)
    return _PY_INC.sub(lambda _m: py_inc, text)


def fix_tree(share_dir, py_inc, np_inc):
    """Rewrite every .cmake file under share_dir that names the build host; return the changed paths."""
    changed = []
    for root, _dirs, files in os.walk(share_dir):
        for name in files:
            if not name.endswith('.cmake'):
                continue
            path = os.path.join(root, name)
            with open(path, encoding='utf-8', errors='surrogateescape') as f:
                text = f.read()
            if '/opt/python/' not in text:
                continue
            new = fix_text(text, py_inc, np_inc)
            if new != text:
                with open(path, 'w', encoding='utf-8', errors='surrogateescape') as f:
                    f.write(new)
                changed.append(path)
    return changed


def main(argv=None):
    """Fix the CMake files under PREFIX/share; print how many changed."""
    argv = sys.argv[1:] if argv is None else argv
    prefix = argv[0] if argv else sys.prefix
    py_inc, np_inc = include_dirs()
    for d in (py_inc, np_inc):
        if not os.path.isdir(d):
            print(f'fix_wheel_cmake: include dir {d} does not exist', file=sys.stderr)
            return 1
    changed = fix_tree(os.path.join(prefix, 'share'), py_inc, np_inc)
    print(f'fix_wheel_cmake: {len(changed)} CMake file(s) rewritten to {py_inc} and {np_inc}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
