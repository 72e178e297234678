"""A worker: a simulation node and a controller node composed in one process, on one executor.

Composition keeps the lockstep round trip inside the process: the lockstep messages go from one node to the
other in-process (:mod:`intra_process`, like rclcpp's intra-process communication; the topics stay on the
graph and go out over DDS too when something else subscribes to them, e.g. ``mtmb topic echo``). The
executor is :mod:`spinning`'s. Run two separate processes (``sim_node`` and ``wbc_node``) for the same
protocol over DDS, across processes or machines.
"""

from typing import List, Optional

from mtmb_ros.nodes import spinning


def main(args: Optional[List[str]] = None) -> None:
    """Run sim_node and wbc_node in one process."""
    from mtmb_ros.nodes.intra_process import connect
    from mtmb_ros.nodes.sim_node import SimNode
    from mtmb_ros.nodes.wbc_node import WbcNode
    spinning.run([SimNode, WbcNode], args, compose=connect)


if __name__ == '__main__':
    main()
