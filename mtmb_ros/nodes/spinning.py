"""The executor every node process of the project spins with.

``rclpy.experimental.EventsExecutor`` answers the lockstep ping-pong about 14x faster than the default
executor here (41.8k vs 3.0k round trips/s between two nodes of one process),
but its ``spin()`` never served a callback with rclpy 7.1.6 (services and parameters timed out), while a
``spin_once`` loop works: :func:`spin` is that loop. ``MTMB_EXECUTOR=single`` selects the default executor.
"""

import os

import rclpy
from rclpy.executors import ExternalShutdownException

from mtmb_ros import ros_env


def make_executor():
    """Return the EventsExecutor (default, when this rclpy has it) or the single-threaded executor."""
    if os.environ.get('MTMB_EXECUTOR', 'events') == 'events':
        try:
            from rclpy.experimental import EventsExecutor
            return EventsExecutor()
        except ImportError:
            pass
    from rclpy.executors import SingleThreadedExecutor
    return SingleThreadedExecutor()


def spin(nodes):
    """Spin ``nodes`` on one executor until shutdown (Ctrl-C raises KeyboardInterrupt as usual)."""
    ex = make_executor()
    for n in nodes:
        ex.add_node(n)
    try:
        while rclpy.ok():
            ex.spin_once(timeout_sec=0.1)
    finally:
        ex.shutdown()


def run(factories, args=None):
    """Run the nodes made by ``factories`` in this process: the ``main()`` of every node of the project.

    Sets the project's ROS environment, ``rclpy.init()``, spins, and on Ctrl-C, SIGTERM-driven shutdown or an
    error destroys the nodes and shuts rclpy down.
    """
    ros_env.apply()
    rclpy.init(args=args)
    nodes = []
    try:
        nodes = [f() for f in factories]
        spin(nodes)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        for n in nodes:
            n.destroy_node()
        rclpy.try_shutdown()
