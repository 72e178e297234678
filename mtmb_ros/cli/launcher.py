"""``mtmb up`` and ``mtmb run``: start the nodes of a plan as supervised child processes, or run one node.

The plan is :mod:`mtmb_ros.cli.launch_plan` (the ``launch:`` section of the config, or the node registry), the
children's life is :mod:`mtmb_ros.cli.supervisor`; ``mtmb demo`` is :mod:`mtmb_ros.cli.demo`.
"""

import argparse
import os
import sys
from typing import List, NoReturn, Tuple

from mtmb_ros import ros_env
from mtmb_ros.cli import discovery, nodes as node_registry
from mtmb_ros.cli.launch_plan import load_config, node_command, plan_nodes, unknown_node_message
from mtmb_ros.cli.ros_tools import CliError
from mtmb_ros.cli.supervisor import DEFAULT_TIMEOUT, DISCOVERY_WINDOW, Launcher, RestartPolicy


def launcher_from_args(args: argparse.Namespace) -> Tuple[Launcher, List[str]]:
    """Return a Launcher for the parsed ``up``/``demo`` arguments, and the skipped executables."""
    config = load_config(args.config)
    specs, skipped = plan_nodes(config, args.workers, separate=getattr(args, 'separate', False),
                                config_path=args.config, workers_only=getattr(args, 'workers_only', False),
                                prefix=getattr(args, 'namespace', None) or '')
    env = dict(os.environ)
    server = discovery.configure(env, getattr(args, 'discovery_server', None), getattr(args, 'serve_discovery', None))
    os.environ.update(env)      # before this process's own participant exists (Launcher.run's session)
    if server is not None:
        specs.insert(0, server)
    launch = config.get('launch') or {}
    timeout = getattr(args, 'timeout', None) or launch.get('timeout', DEFAULT_TIMEOUT)
    policy = RestartPolicy(limit=launch.get('restarts', 5), delay=launch.get('restart_delay', 1.0))
    return Launcher(specs, log_dir=args.log_dir, timeout=timeout, out=getattr(args, 'out', None),
                    policy=policy, discovery_window=launch.get('discovery_window', DISCOVERY_WINDOW)), skipped


def cmd_up(args: argparse.Namespace) -> int:
    """mtmb up [--config FILE] [--workers N] [--log-dir DIR] [--timeout S] [--duration S] [multi-host options]."""
    launcher, skipped = launcher_from_args(args)
    if skipped:
        launcher.say(f"not started (no such node yet): {', '.join(skipped)}")
    return launcher.run(duration=args.duration)


def cmd_run(args: argparse.Namespace) -> NoReturn:
    """mtmb run NODE [args...]: replace this process with the node (like ``ros2 run mtmb_ros NODE``)."""
    registry = node_registry.discover()
    if args.node not in registry:
        raise CliError(unknown_node_message(args.node, registry))
    argv = node_command(args.node, registry[args.node]) + list(args.node_args)
    sys.stdout.flush()
    env = ros_env.discovery_role(ros_env.child_env(), args.node in ros_env.GRAPH_READERS)
    os.execve(argv[0], argv, env)
