"""What the sim node shows a 3-D viewer: the robot (``tf``, ``tf_static``, ``robot_meshes``), its scene (``markers``).

:class:`Viewer` is the sim node's one handle on all of it. :meth:`Viewer.begin` at the start of a viewed frame
sequence (an episode, a reset, the viewer turned on mid-episode) takes the simulator's model: it publishes the
robot's mesh markers (:mod:`mtmb_ros.nodes.mesh_markers`) and static transforms (:mod:`mtmb_ros.nodes.tf_publisher`)
if they changed, and builds the scene's ``visualization_msgs/MarkerArray`` (:class:`MarkerPublisher`: the wall
and the hand targets, world frame; the deletions first). :meth:`Viewer.frame` publishes a frame, to the topics
something subscribes to: the moving joints' transforms and the scene's poses, stamped on the viewer's
:class:`~mtmb_ros.viz.markers.Timeline` (simulated time, shifted so that it never goes back across episodes).
Nothing here is built while the viewer is off.
"""

from typing import Any, Callable, Dict, List, Mapping, Optional, Sequence

import numpy as np
from numpy.typing import ArrayLike
from rclpy.qos import QoSProfile, ReliabilityPolicy
from visualization_msgs.msg import Marker, MarkerArray

from mtmb_ros.nodes import convert
from mtmb_ros.nodes.mesh_markers import MeshPublisher
from mtmb_ros.nodes.tf_publisher import TfPublisher
from mtmb_ros.viz import markers as core

#: Frames come in bursts (simulated time runs faster than the wall clock): a deep reliable history keeps them.
VIEWER_QOS = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
SHAPES = {core.CUBE: Marker.CUBE, core.SPHERE: Marker.SPHERE, core.CYLINDER: Marker.CYLINDER}


def marker_array(shown: Sequence[core.Item], deleted: Sequence[core.Item], frame: str = core.FRAME) -> MarkerArray:
    """Return the MarkerArray of an episode: a DELETE per ``deleted`` item, then an ADD per ``shown`` one."""
    out: List[Marker] = []
    for it in deleted:
        out.append(Marker(ns=it.ns, id=it.id, action=Marker.DELETE))
    for it in shown:
        m = Marker(ns=it.ns, id=it.id, type=SHAPES[it.shape], action=Marker.ADD)
        m.scale.x, m.scale.y, m.scale.z = it.scale
        m.color.r, m.color.g, m.color.b, m.color.a = it.rgba
        out.append(m)
    for m in out:
        m.header.frame_id = frame
    return MarkerArray(markers=out)


def set_frame(msg: MarkerArray, first: int, poses: np.ndarray, t: float) -> MarkerArray:
    """Write the stamp ``t`` (s) into every marker and ``poses`` (x y z qw qx qy qz) into those from ``first``."""
    markers = msg.markers
    if len(markers) - first != len(poses):
        raise ValueError(f'{len(poses)} poses for {len(markers) - first} shown markers')
    stamp = convert.set_time(markers[0].header.stamp, t) if markers else None
    for m in markers:
        m.header.stamp = stamp
    for m, p in zip(markers[first:], poses.tolist()):
        pos, q = m.pose.position, m.pose.orientation
        pos.x, pos.y, pos.z, q.w, q.x, q.y, q.z = p
    return msg


class MarkerPublisher:
    """The ``markers`` topic of a sim node: an array built per episode, its poses written per frame."""

    def __init__(self, node: Any, topic: str = 'markers') -> None:
        self.pub = node.create_publisher(MarkerArray, topic, VIEWER_QOS)
        self._scenes: Dict[int, core.SceneMarkers] = {}     # by id of the (cached, never freed) compiled model
        self._msg: Optional[MarkerArray] = None
        self._first = 0
        self._targets: Mapping[str, ArrayLike] = {}

    def begin(self, model: Any, targets: Mapping[str, ArrayLike]) -> None:
        """Build the array of an episode on ``model`` with hand ``targets`` (the wall as placed now)."""
        scene = self._scenes.get(id(model))
        if scene is None:
            scene = self._scenes[id(model)] = core.SceneMarkers(model)
        shown, deleted = scene.items(targets)
        self._scene, self._targets = scene, dict(targets)
        self._msg, self._first = marker_array(shown, deleted), len(deleted)

    def publish(self, data: Any, t: Optional[float] = None) -> None:
        """Publish the frame of the simulator's ``data``, stamped ``t`` (default: its time); after :meth:`begin`."""
        if self._msg is None:
            raise RuntimeError('MarkerPublisher.publish before begin')
        poses = self._scene.poses(data, self._targets)
        self.pub.publish(set_frame(self._msg, self._first, poses, float(data.time) if t is None else t))


class Viewer:
    """The viewer topics of a sim node; ``listening(pub)`` says how many subscribe to a publisher (cached)."""

    def __init__(self, node: Any, listening: Callable[[Any], int]) -> None:
        self.markers = MarkerPublisher(node)
        self.tf = TfPublisher(node)
        self.meshes = MeshPublisher(node)
        self.timeline = core.Timeline()
        self._listening = listening

    def begin(self, model: Any, data: Any, targets: Mapping[str, ArrayLike], rate: float) -> None:
        """Start a sequence of frames at ``data.time`` on ``model`` at ``rate`` Hz (the robot, the scene)."""
        t = float(data.time)
        self.timeline.begin(t, 1.0 / rate)
        stamp = t + self.timeline.offset
        self.meshes.begin(model, stamp)
        self.tf.begin(model, stamp)
        self.markers.begin(model, targets)

    def frame(self, data: Any) -> None:
        """Publish the frame of the simulator's ``data`` to the topics that have subscribers."""
        t = self.timeline.stamp(float(data.time))
        if self._listening(self.tf.pub):
            self.tf.publish(data, t)
        if self._listening(self.markers.pub):
            self.markers.publish(data, t)
