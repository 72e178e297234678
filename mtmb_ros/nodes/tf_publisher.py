"""The sim node's ``tf`` and ``tf_static`` (``tf2_msgs/TFMessage``; the tree: :mod:`mtmb_ros.viz.tf_tree`).

:class:`TfPublisher` keeps one :class:`~mtmb_ros.viz.tf_tree.TfTree` per simulator model. At the start of a
viewed episode it publishes the fixed joints' transforms on ``tf_static`` (reliable, transient local, depth 1,
as tf2_ros' static broadcaster: a viewer that joins later gets them) when they differ from the last ones sent,
and builds the ``tf`` message of the moving joints; each frame writes the stamp and the transforms into it and
publishes it (reliable, depth 100, as tf2_ros' broadcaster). The topics are relative: a worker in
``/worker_0`` publishes ``/worker_0/tf``, so that several workers' trees (the same frame names) do not mix
(``-r tf:=/tf -r tf_static:=/tf_static`` puts one worker's on the global topics).
"""

from typing import Any, Dict, List, Optional, Sequence, Tuple

from geometry_msgs.msg import TransformStamped
import numpy as np
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from tf2_msgs.msg import TFMessage

from mtmb_ros.nodes import convert
from mtmb_ros.viz.tf_tree import Edge, TfTree

TF_QOS = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
TF_STATIC_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)


def tf_message(edges: Sequence[Edge]) -> TFMessage:
    """Return a TFMessage with one TransformStamped per (parent, child) edge (identity transforms)."""
    out = []
    for parent, child in edges:
        ts = TransformStamped(child_frame_id=child)
        ts.header.frame_id = parent
        ts.transform.rotation.w = 1.0
        out.append(ts)
    return TFMessage(transforms=out)


def set_transforms(msg: TFMessage, values: np.ndarray, t: float) -> TFMessage:
    """Write the stamp ``t`` (s) and ``values`` (rows of x y z qw qx qy qz) into ``msg``'s transforms."""
    ts = msg.transforms
    if len(ts) != len(values):
        raise ValueError(f'{len(values)} transforms for {len(ts)} edges')
    stamp = convert.set_time(ts[0].header.stamp, t) if ts else None
    for m, v in zip(ts, values.tolist()):
        m.header.stamp = stamp
        tr, q = m.transform.translation, m.transform.rotation
        tr.x, tr.y, tr.z, q.w, q.x, q.y, q.z = v
    return msg


class TfPublisher:
    """The ``tf`` and ``tf_static`` topics of a sim node."""

    def __init__(self, node: Any) -> None:
        self.pub = node.create_publisher(TFMessage, 'tf', TF_QOS)
        self.static_pub = node.create_publisher(TFMessage, 'tf_static', TF_STATIC_QOS)
        self._trees: Dict[int, Tuple[TfTree, TFMessage]] = {}   # by id of the (cached, never freed) compiled model
        self._tree: Optional[TfTree] = None
        self._msg: Optional[TFMessage] = None
        self._static_sent: Optional[List[Edge]] = None

    def begin(self, model: Any, t: float) -> None:
        """Take the tree of ``model``; publish its static transforms (stamped ``t``) if they are new."""
        got = self._trees.get(id(model))
        if got is None:
            tree = TfTree(model)
            got = self._trees[id(model)] = (tree, tf_message(tree.edges))
        self._tree, self._msg = got
        tree = got[0]
        if tree.static_edges != self._static_sent:
            self.static_pub.publish(set_transforms(tf_message(tree.static_edges), tree.static(), t))
            self._static_sent = list(tree.static_edges)

    def publish(self, data: Any, t: float) -> None:
        """Publish the transforms of the simulator's ``data``, stamped ``t``, after :meth:`begin`."""
        if self._tree is None or self._msg is None:
            raise RuntimeError('TfPublisher.publish before begin')
        self.pub.publish(set_transforms(self._msg, self._tree.transforms(data), t))
