"""A worker: a simulation node and a controller node composed in one process, on one executor.

Composition keeps the lockstep round trip inside the process. The executor is the single-threaded one:
``rclpy.experimental.EventsExecutor`` (``MTMB_EXECUTOR=events``), faster for this ping-pong in an earlier
trial, never answered the ``run_episode`` service here (rclpy 7.1.6), so it is opt-in only. Run two
separate processes (``sim_node`` and ``wbc_node``) for the same protocol across processes or machines.
"""

import rclpy
from rclpy.executors import ExternalShutdownException

from mtmb_ros import ros_env


def make_executor():
    """Return the fastest single-threaded executor this rclpy has."""
    import os
    if os.environ.get('MTMB_EXECUTOR', 'single') == 'events':   # EventsExecutor hung on services here
        try:
            from rclpy.experimental import EventsExecutor
            return EventsExecutor()
        except ImportError:
            pass
    from rclpy.executors import SingleThreadedExecutor
    return SingleThreadedExecutor()


def main(args=None):
    """Run sim_node and wbc_node in one process."""
    ros_env.apply()
    rclpy.init(args=args)
    nodes = []
    try:
        from mtmb_ros.nodes.sim_node import SimNode
        from mtmb_ros.nodes.wbc_node import WbcNode
        nodes = [SimNode(), WbcNode()]
        ex = make_executor()
        for n in nodes:
            ex.add_node(n)
        ex.spin()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        for n in nodes:
            n.destroy_node()
        rclpy.try_shutdown()


if __name__ == '__main__':
    main()
