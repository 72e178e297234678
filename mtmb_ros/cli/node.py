"""``mtmb node list``: the nodes on the graph, in ``ros2 node list``'s format."""

import argparse
from typing import Any

from mtmb_ros.cli.ros_tools import add_spin_time, emit, Session


def add_parser(sub: Any) -> None:
    """Add the ``node`` command and its verbs to the ``mtmb`` parser."""
    verbs = sub.add_parser('node', help='nodes on the graph').add_subparsers(dest='verb', required=True)
    p = verbs.add_parser('list', help='list nodes')
    p.add_argument('-a', '--all', action='store_true', help='include hidden nodes')
    p.add_argument('-c', '--count-nodes', action='store_true', help='also print the number of nodes')
    add_spin_time(p)


def cmd_list(args: argparse.Namespace) -> int:
    """mtmb node list [-a] [-c] [--spin-time S]."""
    with Session() as s:
        names = s.settled(lambda: s.node_names(args.all), args.spin_time, args.wait_for)
    for name in names:
        emit(args, name)
    if args.count_nodes:
        emit(args, len(names))
    return 0


COMMANDS = {'list': cmd_list}
