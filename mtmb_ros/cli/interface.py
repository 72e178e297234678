"""``mtmb interface list|package|show``: the installed message and service types, from the ament index.

These commands read the installed packages only: they never join the ROS graph.
"""

import argparse
import os
from typing import Any, Dict, List, Optional

from ament_index_python.packages import get_package_share_directory, PackageNotFoundError
from ament_index_python.resources import get_resource, get_resources

from mtmb_ros import msg_yaml
from mtmb_ros.cli.ros_tools import CliError, emit

_PRIMITIVES = {'bool', 'byte', 'char', 'float32', 'float64', 'int8', 'uint8', 'int16', 'uint16', 'int32',
               'uint32', 'int64', 'uint64', 'string', 'wstring'}


def add_parser(sub: Any) -> None:
    """Add the ``interface`` command and its verbs to the ``mtmb`` parser."""
    iface = sub.add_parser('interface', help='message and service types')
    verbs = iface.add_subparsers(dest='verb', required=True)
    p = verbs.add_parser('list', help='list installed interfaces')
    p.add_argument('-m', '--only-msgs', action='store_true')
    p.add_argument('-s', '--only-srvs', action='store_true')
    p.add_argument('-a', '--only-actions', action='store_true')
    p = verbs.add_parser('package', help='interfaces of one package')
    p.add_argument('package')
    p = verbs.add_parser('show', help='show a definition (nested types expanded)')
    p.add_argument('type', help='pkg/msg/Name or pkg/srv/Name')
    p.add_argument('--raw', action='store_true', help='do not expand nested types')


def package_interfaces(package: str) -> List[str]:
    """Return the sorted 'pkg/msg/Name' types of one installed interface package."""
    try:
        content, _prefix = get_resource('rosidl_interfaces', package)
    except LookupError:
        raise CliError(f"unknown interface package '{package}'") from None
    names = set()
    for line in content.splitlines():
        stem, ext = os.path.splitext(line.strip())
        if ext in ('.msg', '.srv', '.action', '.idl') and '/' in stem:
            names.add(f'{package}/{stem}')
    return sorted(names)


def all_interfaces() -> Dict[str, List[str]]:
    """Return {'msg': [...], 'srv': [...], 'action': [...]} of every installed interface package."""
    found: Dict[str, List[str]] = {'msg': [], 'srv': [], 'action': []}
    for package in sorted(get_resources('rosidl_interfaces')):
        for t in package_interfaces(package):
            kind = t.split('/')[1]
            if kind in found:
                found[kind].append(t)
    return found


def interface_file(type_name: str) -> str:
    """Return the path of the installed .msg/.srv/.action file of 'pkg/kind/Name'."""
    pkg, kind, name = msg_yaml.split_type(type_name)
    try:
        share = get_package_share_directory(pkg)
    except PackageNotFoundError:
        raise CliError(f"unknown interface package '{pkg}'") from None
    path = os.path.join(share, kind, f'{name}.{kind}')
    if not os.path.isfile(path):
        raise CliError(f"unknown interface '{pkg}/{kind}/{name}'")
    return path


def _nested_type(field_type: str, package: str) -> Optional[str]:
    base = field_type.split('[')[0].split('<=')[0]
    if base in _PRIMITIVES:
        return None
    if '/' in base:
        pkg, name = base.split('/', 1)
        return f'{pkg}/msg/{name.split("/")[-1]}'
    return f'{package}/msg/{base}'


def show_lines(type_name: str, indent: str = '', expand: bool = True) -> List[str]:
    """Return the definition lines of type_name; nested types are expanded below their field (ros2 style)."""
    pkg = msg_yaml.split_type(type_name)[0]
    with open(interface_file(type_name), encoding='utf-8') as f:
        text = f.read()
    lines = []
    for raw in text.splitlines():
        line = raw.rstrip()
        code = line.split('#', 1)[0].strip()
        if indent:  # nested definitions: fields and constants only, like ros2
            if not code:
                continue
            line = code
        lines.append(indent + line)
        parts = code.split()
        if expand and len(parts) >= 2 and '=' not in code and code != '---':
            nested = _nested_type(parts[0], pkg)
            if nested:
                lines.extend(show_lines(nested, indent + '\t'))
    return lines


def cmd_list(args: argparse.Namespace) -> int:
    """mtmb interface list [-m] [-s] [-a]."""
    found = all_interfaces()
    wanted = [k for k, flag in (('msg', args.only_msgs), ('srv', args.only_srvs), ('action', args.only_actions))
              if flag] or ['msg', 'srv', 'action']
    titles = {'msg': 'Messages:', 'srv': 'Services:', 'action': 'Actions:'}
    for kind in wanted:
        emit(args, titles[kind])
        for t in found[kind]:
            emit(args, f'    {t}')
    return 0


def cmd_package(args: argparse.Namespace) -> int:
    """mtmb interface package PKG."""
    for t in package_interfaces(args.package):
        emit(args, t)
    return 0


def cmd_show(args: argparse.Namespace) -> int:
    """mtmb interface show TYPE."""
    for line in show_lines(args.type, expand=not args.raw):
        emit(args, line)
    return 0


COMMANDS = {'list': cmd_list, 'package': cmd_package, 'show': cmd_show}
