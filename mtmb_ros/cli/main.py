"""``mtmb``: the project's launcher and ROS command line (what ``ros2 launch`` / ``ros2 run`` / ``ros2 ...`` give).

Subcommands: ``up``, ``demo``, ``run``, ``experiment``, ``render``, ``archive-figure``, ``bag``, ``view``, ``node``,
``topic``, ``service``, ``param``, ``interface``, ``reflex``.
The ROS network defaults (:mod:`mtmb_ros.ros_env`) are applied before rclpy is imported. Bad
input gives one ``mtmb: error: ...`` line on stderr and exit code 1; a missing set-up says which make target to run.
"""

import argparse
import importlib
import importlib.util
import os
import sys
from typing import Any, List, Optional, TextIO

from mtmb_ros import ros_env

SETUP_HINT = 'run `make venv` (or `make demo`) in the mtmb_ros repository, then use .venv/bin/mtmb'


#: The command families after the launcher's ``up``, ``demo`` and ``run``: each is a module
#: ``mtmb_ros.cli.<family>`` with ``add_parser(subparsers)`` (its command and verbs) and ``COMMANDS``
#: (verb -> function of the parsed arguments, returning the exit code).
FAMILIES = ('experiment', 'render', 'bag', 'view', 'node', 'topic', 'service', 'param', 'interface', 'reflex')

#: Commands that live in a module of another name (``mtmb archive-figure`` is in ``cli/render.py``).
MODULE_OF = {'archive-figure': 'render'}

#: The launcher's commands (``mtmb_ros.cli.launcher``: up, run; ``mtmb_ros.cli.demo``: demo), defined below.
LAUNCHER_COMMANDS = ('up', 'demo', 'run')


def family_module(family: str) -> Any:
    """Return the module of a command family (imported on first use: it imports rclpy)."""
    return importlib.import_module(f'mtmb_ros.cli.{family}')


def build_parser() -> argparse.ArgumentParser:
    """Return the argparse parser of ``mtmb``."""
    parser = argparse.ArgumentParser(prog='mtmb', description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest='command', metavar='COMMAND', required=True)

    p = sub.add_parser('up', help='start the nodes (launch replacement); Ctrl-C stops them')
    p.add_argument('--config', help='YAML config file (its launch: section lists the nodes)')
    p.add_argument('--workers', type=int, default=None, help='number of worker namespaces /worker_<i>')
    p.add_argument('--separate', action='store_true',
                   help='run sim_node and wbc_node as two processes per worker (default: one composed worker)')
    p.add_argument('--log-dir', help='directory for one log file per node (default: log/up-<time>)')
    p.add_argument('--timeout', type=float, default=None, help='seconds to wait for each node on the graph')
    p.add_argument('--duration', type=float, default=None, help='stop everything after this many seconds')
    p.add_argument('--workers-only', action='store_true',
                   help='start the workers only (a host of workers for an optimizer on another host)')
    p.add_argument('--namespace', default='', help='put the workers in NS/worker_<i> (one per host of a domain)')
    p.add_argument('--serve-discovery', metavar='[ADDR:]PORT',
                   help='also run a Fast DDS discovery server (id 0) listening on ADDR:PORT (doc/scale.md)')
    p.add_argument('--discovery-server', metavar='ADDR:PORT[;...]',
                   help='use these discovery servers (sets ROS_DISCOVERY_SERVER for every node)')

    p = sub.add_parser('demo', help='start workers and the optimizer, run a small experiment (config/demo.yaml), stop')
    p.add_argument('--config', help='YAML config file')
    p.add_argument('--workers', type=int, default=None)
    p.add_argument('--log-dir')

    p = sub.add_parser('run', help='run one node of mtmb_ros (like `ros2 run mtmb_ros NODE`)')
    p.add_argument('node', help='node executable name')
    p.add_argument('node_args', nargs=argparse.REMAINDER, help='arguments for the node, e.g. --ros-args ...')

    for family in FAMILIES:
        family_module(family).add_parser(sub)
    return parser


def check_setup() -> Optional[str]:
    """Return an error message if rclpy or mtmb_interfaces is missing from this Python, else None."""
    for module, what in (('rclpy', 'rclpy (ROS 2 Jazzy wheels)'), ('mtmb_interfaces', 'mtmb_interfaces')):
        try:
            found = importlib.util.find_spec(module) is not None
        except (ImportError, ValueError):
            found = False
        if not found:
            hint = SETUP_HINT if module == 'rclpy' else \
                'run `make interfaces` (or `make demo`) in the mtmb_ros repository'
            return f'{what} is not installed for {sys.executable}: {hint}'
    return None


def _dispatch(args: argparse.Namespace) -> int:
    if args.command in LAUNCHER_COMMANDS:
        from mtmb_ros.cli import demo, launcher
        commands = {'up': launcher.cmd_up, 'demo': demo.cmd_demo, 'run': launcher.cmd_run}
        return commands[args.command](args)
    module = family_module(MODULE_OF.get(args.command, args.command))
    return module.COMMANDS[getattr(args, 'verb', None) or args.command](args)


def main(argv: Optional[List[str]] = None, out: Optional[TextIO] = None) -> int:
    """Run ``mtmb`` with argv (default: sys.argv[1:]); return the exit code."""
    ros_env.apply()
    if os.environ.get('ROS_DISCOVERY_SERVER') and not os.environ.get('ROS_SUPER_CLIENT'):
        os.environ['ROS_SUPER_CLIENT'] = 'TRUE'     # the commands read the whole graph (ros_env)
    args = build_parser().parse_args(argv)
    args.out = out
    problem = check_setup()
    if problem:
        print(f'mtmb: {problem}', file=sys.stderr)
        return 2
    from mtmb_ros import msg_yaml
    from mtmb_ros.cli import ros_tools
    try:
        return _dispatch(args)
    except (ros_tools.CliError, msg_yaml.ConversionError) as exc:
        print(f'mtmb: error: {exc}', file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        return 130
    except BrokenPipeError:  # e.g. `mtmb topic echo ... | head`
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return 0


if __name__ == '__main__':
    sys.exit(main())
