"""The executor every node process of the project spins with.

``rclpy.experimental.EventsExecutor`` answers the lockstep ping-pong about 14x faster than the default
executor here (41.8k vs 3.0k round trips/s between two nodes of one process),
but its ``spin()`` never served a callback with rclpy 7.1.6 (services and parameters timed out), while a
``spin_once`` loop works: :func:`spin` is that loop. ``MTMB_EXECUTOR=single`` selects the default executor.
A composed worker also serves the in-process lockstep deliveries of an :class:`intra_process.Link` here.
"""

from collections import deque
import os
import signal
import threading
import time
from typing import Callable, List, Optional, Sequence, TYPE_CHECKING

import rclpy
from rclpy.executors import Executor, ExternalShutdownException
from rclpy.signals import SignalHandlerOptions

from mtmb_ros import ros_env

if TYPE_CHECKING:
    from rclpy.node import Node

    from mtmb_ros.nodes.intra_process import Link


def make_executor() -> Executor:
    """Return the EventsExecutor (default, when this rclpy has it) or the single-threaded executor."""
    if os.environ.get('MTMB_EXECUTOR', 'events') == 'events':
        try:
            from rclpy.experimental import EventsExecutor
            return EventsExecutor()
        except ImportError:
            pass
    from rclpy.executors import SingleThreadedExecutor
    return SingleThreadedExecutor()


# While in-process deliveries are queued, the executor gets one round this often (s): a spin_once costs
# 50-100 us even with nothing to do, a control step about 1 ms; the sim node's watchdog timer runs every 50 ms.
SERVE_EXECUTOR_EVERY = 0.01


def spin(nodes: Sequence['Node'], link: Optional['Link'] = None, stop: Optional[threading.Event] = None) -> None:
    """Spin ``nodes`` on one executor until shutdown or ``stop`` is set.

    With ``link`` (an :class:`intra_process.Link`), its queued deliveries are served first, in order.
    """
    ex = make_executor()
    for n in nodes:
        ex.add_node(n)
    queue = link.queue if link is not None else deque()
    stop = stop or threading.Event()
    try:
        served = time.monotonic()
        while rclpy.ok() and not stop.is_set():
            if queue:
                callback, args = queue.popleft()
                callback(*args)
                if time.monotonic() - served < SERVE_EXECUTOR_EVERY:
                    continue
                ex.spin_once(timeout_sec=0.0)
            else:
                ex.spin_once(timeout_sec=0.1)
            served = time.monotonic()
    finally:
        ex.shutdown()


def run(factories: Sequence[Callable[[], 'Node']], args: Optional[List[str]] = None,
        compose: Optional[Callable[..., Optional['Link']]] = None) -> None:
    """Run the nodes made by ``factories`` in this process: the ``main()`` of every node of the project.

    Sets the project's ROS environment, ``rclpy.init()``, spins, and on Ctrl-C, SIGTERM-driven shutdown or an
    error destroys the nodes and shuts rclpy down. ``compose(*nodes)``, if given, may return an
    :class:`intra_process.Link` between them.
    """
    ros_env.apply()
    # rclpy's own handlers shut the context down from the signal, under a running callback (whose next
    # publish then fails), and the KeyboardInterrupt they raise can surface inside the C++ executor as a
    # RuntimeError (exit code 1). A signal here only asks the loop to stop after the current callback.
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    stop = _stop_on_signals()
    nodes: List['Node'] = []
    try:
        nodes = [f() for f in factories]
        spin(nodes, compose(*nodes) if compose is not None else None, stop)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        for n in nodes:
            n.destroy_node()
        rclpy.try_shutdown()


def _stop_on_signals() -> threading.Event:
    """Return an event that SIGINT or SIGTERM sets; a second SIGINT raises KeyboardInterrupt (a stuck callback)."""
    stop = threading.Event()

    def handler(signum: int, frame: object) -> None:
        stop.set()
        signal.signal(signal.SIGINT, signal.default_int_handler)

    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, handler)
    return stop
