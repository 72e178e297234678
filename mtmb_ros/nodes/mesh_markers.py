"""The robot's self-contained mesh markers, ``robot_meshes``.

The items are :mod:`mtmb_ros.viz.meshes`', the bytes :mod:`mtmb_ros.viz.mesh_cdr`'s.

One ``visualization_msgs/MarkerArray``: a ``DELETE`` per visual of a link the model lacks (amputated), then per
visual a ``TRIANGLE_LIST`` with its triangles (or its primitive), in its link's frame, ``frame_locked``: the
links' ``tf`` transforms move it. The topic is reliable, transient local, depth 1 (a viewer that joins later,
or a bag recorded later, gets it). It is published, as serialized bytes, when the viewer starts on a model
whose set of links differs from the last one sent.
"""

from typing import Any, Optional, Tuple

from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from visualization_msgs.msg import MarkerArray

from mtmb_ros.viz import meshes as core
from mtmb_ros.viz.markers import ROBOT_NS
from mtmb_ros.viz.mesh_cdr import mesh_array

MESH_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)


class MeshPublisher:
    """The ``robot_meshes`` topic of a sim node."""

    def __init__(self, node: Any, topic: str = 'robot_meshes') -> None:
        self.pub = node.create_publisher(MarkerArray, topic, MESH_QOS)
        self._sent: Optional[Tuple[int, ...]] = None        # the visuals missing from the model sent last

    def begin(self, model: Any, t: float) -> None:
        """Publish the robot of ``model`` (stamped ``t`` s) unless its set of links is the one sent last."""
        items, missing = core.robot_items(model)
        key = tuple(missing)
        if key == self._sent:
            return
        self.pub.publish(mesh_array(items, missing, int(round(t * 1e9)), ROBOT_NS))     # about 30 ms
        self._sent = key
