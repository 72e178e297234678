"""``mtmb view [TOPIC...] [--host H] [--port P] [--duration S]``: the live topics in Foxglove.

The server is :mod:`mtmb_ros.bag.live`.

Serves the named topics, or every topic but the workers' lockstep (including topics that appear later: a
subscriber to ``sim_step`` would make a composed worker send every step over DDS), over Foxglove's WebSocket
protocol until Ctrl-C / SIGTERM or the duration. Open Foxglove, **Open connection**, **Foxglove WebSocket**,
``ws://127.0.0.1:8765``.
"""

import argparse
import signal
from types import FrameType
from typing import Any, Optional

from mtmb_ros.cli.ros_tools import CliError

#: Left out of ``mtmb view`` without topics: the lockstep of the workers, thousands of messages a second.
LOCKSTEP = ('episode_start', 'sim_step', 'controller_command')


def add_parser(sub: Any) -> None:
    """Add ``view`` to the ``mtmb`` parser."""
    p = sub.add_parser('view', help='serve the live topics to Foxglove (WebSocket, 127.0.0.1:8765)')
    p.add_argument('topics', nargs='*',
                   help='topics to serve (default: every topic but the lockstep, also those that appear later)')
    p.add_argument('--host', default='127.0.0.1', help='address to bind to (default 127.0.0.1: this machine only)')
    p.add_argument('--port', type=int, default=8765, help='port (default 8765; 0: any free port, printed)')
    p.add_argument('--duration', type=float, default=0.0, help='stop after S seconds (0: until Ctrl-C)')


def cmd_view(args: argparse.Namespace) -> int:
    """mtmb view [TOPIC...] [--host H] [--port P] [--duration S]."""
    from mtmb_ros.bag.live import FoxgloveSink
    from mtmb_ros.bag.mcap_bag import BagError
    from mtmb_ros.bag.ros import Recorder
    from mtmb_ros.cli.bag import _Ros, follow
    if args.duration < 0:
        raise CliError('--duration must be >= 0')
    if not 0 <= args.port <= 65535:
        raise CliError(f'--port must be in [0, 65535], got {args.port}')
    out = args.out
    stop = {'now': False}

    def on_signal(signum: int, frame: Optional[FrameType]) -> None:
        stop['now'] = True
    try:
        sink = FoxgloveSink(args.host, args.port)
    except BagError as e:
        raise CliError(str(e)) from None
    old = {s: signal.signal(s, on_signal) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        with _Ros('mtmb_view') as ros:
            rec = Recorder(ros.node, sink, args.topics, not args.topics,
                           log=lambda text: print(text, file=out, flush=True), exclude=LOCKSTEP)
            print(f'Serving on ws://{args.host}:{sink.port}', file=out, flush=True)
            follow(rec, ros, stop, args.duration, each=sink.flush)
            rec.close()
    finally:
        sink.close()
        for s, handler in old.items():
            signal.signal(s, handler)
    print(f'Served {sum(sink.counts.values())} messages on {len(sink.counts)} topics', file=out, flush=True)
    return 0


COMMANDS = {'view': cmd_view}
