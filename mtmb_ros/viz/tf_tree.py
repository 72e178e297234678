"""The robot's transform tree for ``/tf`` and ``/tf_static``, from MuJoCo's bodies (no ROS).

Every link of ``talos_reduced.urdf`` is a MuJoCo body of the same name, whose frame is the link's frame (the
model is compiled with ``fusestatic="false"``), and MuJoCo's body tree is the URDF's joint tree. So each
transform is a body's pose in its parent body's frame:

- ``world -> base_link``: the free joint's pose;
- ``parent -> child`` for every body with a joint (the 32 revolute joints): computed per frame from the
  forward kinematics of the simulator's state (on a copy of its data: the simulator's arrays are never
  written), ``p = R_parent^T (x_child - x_parent)``, ``q = conj(q_parent) q_child``;
- ``parent -> child`` for every body without a joint (the URDF's fixed joints): constant, MuJoCo's
  ``body_pos`` / ``body_quat``, for ``/tf_static``.

An amputated link is no body of the damaged model, so it gets no transform. :class:`TfTree` gives the frame
names and the values; the sim node turns them into ``tf2_msgs/TFMessage`` (:mod:`mtmb_ros.nodes.tf_publisher`).
"""

from typing import Any, List, Tuple

import numpy as np

from mtmb_ros.robot.model import ROOT_BODY
from mtmb_ros.viz.markers import FRAME, quat_mul

Edge = Tuple[str, str]          # (parent frame, child frame)


def quat_conj(q: np.ndarray) -> np.ndarray:
    """Return the conjugates of quaternions (w, x, y, z) along the last axis."""
    return q * np.array([1.0, -1.0, -1.0, -1.0])


class TfTree:
    """The transforms of the robot bodies of one compiled MuJoCo model (a Talos, maybe amputated)."""

    def __init__(self, model: Any) -> None:
        import mujoco
        self._mj = mujoco
        self.model = model
        self._data = mujoco.MjData(model)
        root = model.body(ROOT_BODY).id
        robot = [b for b in range(1, model.nbody) if model.body_rootid[b] == model.body_rootid[root]]
        moving = [b for b in robot if b == root or model.body_jntnum[b] > 0]
        fixed = [b for b in robot if b != root and model.body_jntnum[b] == 0]
        self._child = np.array(moving, dtype=np.int64)
        self._parent = np.array([model.body_parentid[b] for b in moving], dtype=np.int64)
        self.edges: List[Edge] = [(self._name(model.body_parentid[b]), self._name(b)) for b in moving]
        self.static_edges: List[Edge] = [(self._name(model.body_parentid[b]), self._name(b)) for b in fixed]
        self._static = np.hstack([model.body_pos[fixed], model.body_quat[fixed]]).reshape(-1, 7)

    def _name(self, body: int) -> str:
        return FRAME if body == 0 else self.model.body(int(body)).name

    def static(self) -> np.ndarray:
        """Return the constant transforms of :attr:`static_edges`: rows of x, y, z, qw, qx, qy, qz."""
        return self._static.copy()

    def transforms(self, data: Any) -> np.ndarray:
        """Return the transforms of :attr:`edges` at ``data``'s state (only read): rows of x, y, z, qw, qx, qy, qz."""
        mj, m, d = self._mj, self.model, self._data
        d.qpos[:] = data.qpos
        d.mocap_pos[:] = data.mocap_pos
        d.mocap_quat[:] = data.mocap_quat
        mj.mj_kinematics(m, d)
        c, p = self._child, self._parent
        rot = d.xmat[p].reshape(-1, 3, 3)
        out = np.empty((len(c), 7))
        out[:, :3] = np.einsum('nji,nj->ni', rot, d.xpos[c] - d.xpos[p])
        out[:, 3:] = quat_mul(quat_conj(d.xquat[p]), d.xquat[c])
        return out
