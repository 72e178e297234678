"""The robot's state between models, and its conversions to and from the controller's configuration.

:class:`RobotState` is in MuJoCo's conventions and the description's joint order; the controller's is Pinocchio's.
"""

from dataclasses import dataclass
from typing import Tuple, TYPE_CHECKING

import numpy as np

from mtmb_ros.robot.model import RobotDescription

if TYPE_CHECKING:
    from mtmb_ros.control.wbc import WholeBodyController


@dataclass
class RobotState:
    """Simulator state in description terms (free joint + joints by name order), model independent."""

    time: float
    base_qpos: np.ndarray      # x y z qw qx qy qz (MuJoCo convention)
    base_qvel: np.ndarray      # world linear, local angular (MuJoCo convention)
    q: np.ndarray              # joint positions, description order
    v: np.ndarray              # joint velocities, description order

    def copy(self) -> 'RobotState':
        return RobotState(self.time, self.base_qpos.copy(), self.base_qvel.copy(), self.q.copy(), self.v.copy())


def measured_pin_state(state: RobotState, ctl: 'WholeBodyController') -> Tuple[np.ndarray, np.ndarray]:
    """Return a :class:`RobotState` in the controller's (Pinocchio) convention, for closed-loop control.

    A pure function of the state's arrays, so that the same state gives the same (q, v) in-process and on
    the far side of a ROS topic. Joints absent from the damaged robot keep the model's values.
    """
    q = ctl.q.copy()
    v = np.zeros(ctl.nv)
    q[:3] = state.base_qpos[:3]
    w, x, y, z = state.base_qpos[3:7]
    q[3:7] = [x, y, z, w]
    R = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                  [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                  [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])
    v[:3] = R.T @ state.base_qvel[:3]     # MuJoCo: world-frame linear velocity; Pinocchio: local
    v[3:6] = state.base_qvel[3:6]         # both local
    present = ~np.isnan(state.q)
    q[ctl.q_idx] = np.where(present, state.q, ctl.q[ctl.q_idx])
    v[ctl.v_idx] = np.where(present, state.v, 0.0)
    return q, v


def pin_to_robot_state(ctl: 'WholeBodyController', t: float) -> RobotState:
    """Return a :class:`RobotState` with the controller's own configuration (used to start from its pose)."""
    q = ctl.q
    x, y, z, w = q[3:7]
    return RobotState(t, np.array([q[0], q[1], q[2], w, x, y, z]), np.zeros(6), q[ctl.q_idx].copy(),
                      np.zeros(ctl.n))


def half_sitting_state(desc: RobotDescription, t: float = 0.0) -> RobotState:
    """Return the SRDF half-sitting pose at rest, feet on the floor."""
    return RobotState(t, np.array([0, 0, desc.base_height, 1, 0, 0, 0.0]), np.zeros(6),
                      desc.half_sitting.copy(), np.zeros(desc.n_joints))
