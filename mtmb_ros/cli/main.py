"""``mtmb``: the project's launcher and ROS command line (what ``ros2 launch`` / ``ros2 run`` / ``ros2 ...`` give).

Subcommands: ``up``, ``demo``, ``run``, ``experiment``, ``render``, ``archive-figure``, ``bag``, ``node``,
``topic``, ``service``, ``param``, ``interface``.
The ROS network defaults (:mod:`mtmb_ros.ros_env`) are applied before rclpy is imported. Bad
input gives one ``mtmb: error: ...`` line on stderr and exit code 1; a missing set-up says which make target to run.
"""

import argparse
import importlib.util
import os
import sys

from mtmb_ros import ros_env

SETUP_HINT = 'run `make venv` (or `make demo`) in the mtmb_ros repository, then use .venv/bin/mtmb'


def _add_spin_time(p, default=3.5):
    p.add_argument('--spin-time', type=float, default=default,
                   help='max seconds to let discovery run (stops earlier once the graph is stable)')


def build_parser():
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

    p = sub.add_parser('demo', help='start workers and the optimizer, run a small experiment (config/demo.yaml), stop')
    p.add_argument('--config', help='YAML config file')
    p.add_argument('--workers', type=int, default=None)
    p.add_argument('--log-dir')

    p = sub.add_parser('run', help='run one node of mtmb_ros (like `ros2 run mtmb_ros NODE`)')
    p.add_argument('node', help='node executable name')
    p.add_argument('node_args', nargs=argparse.REMAINDER, help='arguments for the node, e.g. --ros-args ...')

    node = sub.add_parser('node', help='nodes on the graph').add_subparsers(dest='verb', required=True)
    p = node.add_parser('list', help='list nodes')
    p.add_argument('-a', '--all', action='store_true', help='include hidden nodes')
    p.add_argument('-c', '--count-nodes', action='store_true', help='also print the number of nodes')
    _add_spin_time(p)

    topic = sub.add_parser('topic', help='topics').add_subparsers(dest='verb', required=True)
    p = topic.add_parser('list', help='list topics')
    p.add_argument('-t', '--show-types', action='store_true')
    p.add_argument('-c', '--count-topics', action='store_true')
    p.add_argument('--include-hidden-topics', dest='include_hidden', action='store_true')
    _add_spin_time(p)
    p = topic.add_parser('info', help='type and publisher/subscription counts')
    p.add_argument('topic')
    _add_spin_time(p, 5.0)
    p = topic.add_parser('echo', help='print messages as YAML')
    p.add_argument('topic')
    p.add_argument('type', nargs='?', help='message type (default: from the graph)')
    p.add_argument('--once', action='store_true', help='print one message and exit')
    p.add_argument('--count', type=int, default=0, help='exit after N messages')
    p.add_argument('--timeout', type=float, default=0.0, help='exit after S seconds (error if nothing came)')
    p = topic.add_parser('hz', help='print the publishing rate')
    p.add_argument('topic')
    p.add_argument('type', nargs='?')
    p.add_argument('--window', '-w', type=int, default=10000, help='number of intervals averaged')
    p.add_argument('--duration', type=float, default=0.0, help='exit after S seconds')
    p.add_argument('--reports', type=int, default=0, help='exit after N reports (one per second)')
    p.add_argument('--timeout', type=float, default=5.0, help='seconds to wait for the topic and 2 messages')
    p = topic.add_parser('pub', help='publish a message given as YAML')
    p.add_argument('topic')
    p.add_argument('type')
    p.add_argument('values', nargs='?', default='', help="YAML, e.g. \"{data: 'hi'}\"")
    g = p.add_mutually_exclusive_group()
    g.add_argument('-1', '--once', action='store_true')
    g.add_argument('-t', '--times', type=int, default=0, help='publish N times')
    p.add_argument('-r', '--rate', type=float, default=1.0, help='Hz (default 1)')
    p.add_argument('-w', '--wait-matching-subscriptions', type=int, default=None,
                   help='wait for N subscriptions first (default 1 with --once/--times, else 0)')
    p.add_argument('--wait-timeout', type=float, default=2.0)

    service = sub.add_parser('service', help='services').add_subparsers(dest='verb', required=True)
    p = service.add_parser('list', help='list services')
    p.add_argument('-t', '--show-types', action='store_true')
    p.add_argument('-c', '--count-services', action='store_true')
    p.add_argument('--include-hidden-services', dest='include_hidden', action='store_true')
    _add_spin_time(p)
    p = service.add_parser('type', help='type of a service')
    p.add_argument('service')
    p.add_argument('--timeout', type=float, default=5.0)
    p = service.add_parser('call', help='call a service with a request given as YAML')
    p.add_argument('service')
    p.add_argument('type', help='service type, e.g. std_srvs/srv/SetBool')
    p.add_argument('values', nargs='?', default='', help="YAML request, e.g. '{data: true}'")
    p.add_argument('--timeout', type=float, default=10.0, help='seconds to wait for the service and reply')

    param = sub.add_parser('param', help='node parameters').add_subparsers(dest='verb', required=True)
    p = param.add_parser('list', help='list parameters of one node or all')
    p.add_argument('node', nargs='?')
    p.add_argument('--timeout', type=float, default=5.0)
    p = param.add_parser('get', help='get a parameter')
    p.add_argument('node')
    p.add_argument('name')
    p.add_argument('--timeout', type=float, default=5.0)
    p = param.add_parser('set', help='set a parameter (value as YAML: 3, 1.5, true, [1, 2], text)')
    p.add_argument('node')
    p.add_argument('name')
    p.add_argument('value')
    p.add_argument('--timeout', type=float, default=5.0)

    from mtmb_ros.cli import bag, experiment, render
    experiment.add_parser(sub)
    render.add_parser(sub)
    bag.add_parser(sub)

    iface = sub.add_parser('interface', help='message and service types')
    iface = iface.add_subparsers(dest='verb', required=True)
    p = iface.add_parser('list', help='list installed interfaces')
    p.add_argument('-m', '--only-msgs', action='store_true')
    p.add_argument('-s', '--only-srvs', action='store_true')
    p.add_argument('-a', '--only-actions', action='store_true')
    p = iface.add_parser('package', help='interfaces of one package')
    p.add_argument('package')
    p = iface.add_parser('show', help='show a definition (nested types expanded)')
    p.add_argument('type', help='pkg/msg/Name or pkg/srv/Name')
    p.add_argument('--raw', action='store_true', help='do not expand nested types')
    return parser


def check_setup():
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


def _dispatch(args):
    if args.command in ('up', 'demo', 'run'):
        from mtmb_ros.cli import launcher
        return {'up': launcher.cmd_up, 'demo': launcher.cmd_demo, 'run': launcher.cmd_run}[args.command](args)
    if args.command == 'experiment':
        from mtmb_ros.cli import experiment
        return experiment.COMMANDS[args.verb](args)
    if args.command in ('render', 'archive-figure'):
        from mtmb_ros.cli import render
        return render.COMMANDS[args.command](args)
    if args.command == 'bag':
        from mtmb_ros.cli import bag
        return bag.COMMANDS[args.verb](args)
    from mtmb_ros.cli import ros_tools
    return getattr(ros_tools, f'cmd_{args.command}_{args.verb}')(args)


def main(argv=None, out=None):
    """Run ``mtmb`` with argv (default: sys.argv[1:]); return the exit code."""
    ros_env.apply()
    args = build_parser().parse_args(argv)
    args.out = out
    problem = check_setup()
    if problem:
        print(f'mtmb: {problem}', file=sys.stderr)
        return 2
    from mtmb_ros.cli import msg_yaml, ros_tools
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
