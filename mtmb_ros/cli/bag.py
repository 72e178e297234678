"""``mtmb bag record|info|play``: ROS 2 bags in MCAP (what ``ros2 bag ... -s mcap`` does; core: :mod:`mtmb_ros.bag`).

``record TOPIC... [-a] -o FOLDER [--duration S]`` records a rosbag2 bag folder (``metadata.yaml`` and
``FOLDER_0.mcap``) until Ctrl-C / SIGTERM or the duration; ``info BAG`` prints the topics, types, counts and
times; ``play BAG [--rate R] [--clock]`` publishes the messages with their recorded QoS. ``BAG`` is a bag
folder or an ``.mcap`` file.
"""

import argparse
import os
import signal
import time
from types import FrameType
from typing import Any, Callable, Dict, Optional

from mtmb_ros.cli.ros_tools import CliError


def follow(rec: Any, ros: Any, stop: Dict[str, bool], duration: Optional[float],
           each: Optional[Callable[[], None]] = None) -> None:
    """Spin ``ros`` until ``stop['now']`` or ``duration`` s, polling the recorder's topics every 0.1 s."""
    end = time.monotonic() + duration if duration else None
    last_poll = 0.0
    while not stop['now'] and (end is None or time.monotonic() < end):
        if time.monotonic() - last_poll > 0.1:
            rec.poll()
            last_poll = time.monotonic()
        if each is not None:
            each()
        ros.spin(0.05)


def add_parser(sub: Any) -> None:
    """Add ``bag`` and its verbs to the ``mtmb`` parser."""
    bag = sub.add_parser('bag', help='record topics to a ROS 2 bag (folder, MCAP), inspect it, play it back')
    verbs = bag.add_subparsers(dest='verb', required=True)
    p = verbs.add_parser('record', help='record topics (CDR, with their schemas) into a rosbag2 bag folder')
    p.add_argument('topics', nargs='*', help='topics to record (absolute, or relative to /)')
    p.add_argument('-a', '--all', action='store_true', help='record every topic, including ones that appear later')
    p.add_argument('--include-hidden-topics', action='store_true', help='with -a: hidden topics too')
    p.add_argument('-o', '--output', default=None,
                   help='the bag folder to create (default: rosbag2_<UTC time>)')
    p.add_argument('--duration', type=float, default=0.0, help='stop after S seconds (0: until Ctrl-C)')
    p = verbs.add_parser('info', help='print what a bag holds')
    p.add_argument('file', metavar='BAG', help='a bag folder or an .mcap file')
    p = verbs.add_parser('play', help='publish the messages of a bag')
    p.add_argument('file', metavar='BAG', help='a bag folder or an .mcap file')
    p.add_argument('-r', '--rate', type=float, default=1.0, help='playback speed factor (default 1)')
    p.add_argument('--clock', action='store_true',
                   help='publish /clock (rosgraph_msgs/Clock) with the bag time before each message')
    p.add_argument('--topics', nargs='+', default=None, help='play only these topics')
    p.add_argument('--wait-for-subscribers', type=float, default=0.0, metavar='S',
                   help='first wait up to S s until every topic has a subscriber')


class _Ros:
    """An rclpy context, a node and an executor of its own (Ctrl-C stays a KeyboardInterrupt)."""

    def __init__(self, name: str) -> None:
        import rclpy
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.signals import SignalHandlerOptions
        self._rclpy = rclpy
        self.ctx = rclpy.Context()
        rclpy.init(context=self.ctx, signal_handler_options=SignalHandlerOptions.NO)
        self.node = rclpy.create_node(name, context=self.ctx, start_parameter_services=False)
        self.executor = SingleThreadedExecutor(context=self.ctx)
        self.executor.add_node(self.node)

    def spin(self, dt: float) -> None:
        """Run the executor's callbacks for at most ``dt`` s."""
        self.executor.spin_once(timeout_sec=max(dt, 0.0))

    def __enter__(self) -> '_Ros':
        return self

    def __exit__(self, *exc: Any) -> None:
        self.executor.shutdown(timeout_sec=2.0)
        self.node.destroy_node()
        self._rclpy.shutdown(context=self.ctx)


def cmd_record(args: argparse.Namespace) -> int:
    """mtmb bag record TOPIC... [-a] -o FOLDER [--duration S]."""
    from mtmb_ros.bag.mcap_bag import BagError
    from mtmb_ros.bag.ros import Recorder
    from mtmb_ros.bag.rosbag2 import FolderWriter
    if not args.topics and not args.all:
        raise CliError('name the topics to record, or -a for all')
    if args.duration < 0:
        raise CliError('--duration must be >= 0')
    path = args.output or time.strftime('rosbag2_%Y_%m_%d-%H_%M_%S', time.gmtime())
    if path.endswith('.mcap'):
        raise CliError(f'{path}: -o names the bag folder (rosbag2 writes FOLDER/metadata.yaml and FOLDER_0.mcap)')
    if os.path.exists(path):
        raise CliError(f'{path} exists: choose another output')
    try:
        writer = FolderWriter(path)
    except (BagError, OSError) as e:
        raise CliError(str(e)) from None
    stop = {'now': False}

    # Ctrl-C and SIGTERM set a flag the loop reads: a KeyboardInterrupt raised inside the executor's spin_once
    # can leave its work count raised, and executor.shutdown() then waits for ever (the recorder hung on exit).
    def on_signal(signum: int, frame: Optional[FrameType]) -> None:
        stop['now'] = True
    old = {s: signal.signal(s, on_signal) for s in (signal.SIGINT, signal.SIGTERM)}
    out = args.out
    try:
        with _Ros('mtmb_bag_recorder') as ros, writer:
            rec = Recorder(ros.node, writer, args.topics, args.all, args.include_hidden_topics,
                           log=lambda text: print(text, file=out, flush=True))
            print(f'Recording to {path}', file=out, flush=True)
            follow(rec, ros, stop, args.duration)
            rec.close()
            counts = dict(writer.counts)
    finally:
        for s, handler in old.items():
            signal.signal(s, handler)
    total = sum(counts.values())
    print(f'Recorded {total} messages on {len(counts)} topics to {path}', file=out, flush=True)
    return 0


def cmd_info(args: argparse.Namespace) -> int:
    """mtmb bag info BAG."""
    from mtmb_ros.bag import mcap_bag
    try:
        print(mcap_bag.format_info(mcap_bag.info(_bag_file(args.file))), file=args.out)
    except mcap_bag.BagError as e:
        raise CliError(str(e)) from None
    return 0


def cmd_play(args: argparse.Namespace) -> int:
    """mtmb bag play BAG [--rate R] [--clock]."""
    from mtmb_ros.bag import mcap_bag
    from mtmb_ros.bag.ros import Player
    if not args.rate > 0:
        raise CliError('--rate must be > 0')
    try:
        path = _bag_file(args.file)
    except mcap_bag.BagError as e:
        raise CliError(str(e)) from None
    out = args.out
    with _Ros('mtmb_bag_player') as ros:
        try:
            player = Player(ros.node, path, args.topics, args.rate, args.clock)
        except (mcap_bag.BagError, ImportError, AttributeError, ValueError) as e:
            raise CliError(str(e)) from None
        if args.wait_for_subscribers > 0:
            alone = player.wait_for_subscribers(ros.spin, args.wait_for_subscribers)
            if alone:
                print(f'no subscriber after {args.wait_for_subscribers:g} s on: {", ".join(alone)}', file=out)
        try:
            n = player.play(ros.spin)
        except KeyboardInterrupt:
            n = sum(player.published.values())
        acked = player.wait_for_acks()
        print(f'Played {n} messages of {args.file}' + ('' if acked else ' (not all acknowledged)'),
              file=out, flush=True)
    return 0


def _bag_file(path: str) -> str:
    """Return the one MCAP file of a bag folder or file (``BagError`` if there is none, or several)."""
    from mtmb_ros.bag.mcap_bag import BagError
    from mtmb_ros.bag.rosbag2 import bag_files
    files = bag_files(path)
    if len(files) != 1:
        raise BagError(f'{path}: a bag split into {len(files)} files is not read here')
    return files[0]


COMMANDS = {'record': cmd_record, 'info': cmd_info, 'play': cmd_play}
