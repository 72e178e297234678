"""mtmb_ros: Multi-Task Multi-Behavior MAP-Elites for fall-avoidance reflexes of a damaged Talos, on ROS 2."""

__version__ = '0.1.0'
