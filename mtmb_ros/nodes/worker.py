"""A worker: a simulation node and a controller node composed in one process, on one executor.

Composition keeps the lockstep round trip inside the process; the executor is :mod:`spinning`'s. Run two
separate processes (``sim_node`` and ``wbc_node``) for the same protocol across processes or machines.
"""

import rclpy
from rclpy.executors import ExternalShutdownException

from mtmb_ros import ros_env
from mtmb_ros.nodes import spinning


def main(args=None):
    """Run sim_node and wbc_node in one process."""
    ros_env.apply()
    rclpy.init(args=args)
    nodes = []
    try:
        from mtmb_ros.nodes.sim_node import SimNode
        from mtmb_ros.nodes.wbc_node import WbcNode
        nodes = [SimNode(), WbcNode()]
        spinning.spin(nodes)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        for n in nodes:
            n.destroy_node()
        rclpy.try_shutdown()


if __name__ == '__main__':
    main()
