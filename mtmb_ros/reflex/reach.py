"""Where the hands are on the wall at the fault: the posture features seen from the wall.

A command is a point on the wall; what decides whether the arm can reach it and lean on it is where the hand
already is. From the Talos situation features (joint positions, base pose, wall distance and angle) this
computes each hand's position in the wall's coordinates (X along the wall, Z height; the command's axes) by
Pinocchio forward kinematics of the robot description, the same point (the gripper base frame) that the
controller drives to the command and the simulator reports as the hand's position.
"""

from functools import lru_cache
from typing import Any, Sequence, Tuple

import numpy as np
from numpy.typing import ArrayLike

from .features import talos_joints

HAND_ORDER = ('right', 'left')


@lru_cache(maxsize=4)
def _kinematics(joint_names: Tuple[str, ...]) -> Tuple[Any, Any, np.ndarray, Tuple[int, int]]:
    """Return the Pinocchio model, its data, the q index of each feature joint and the hands' frame ids."""
    from mtmb_ros.robot.model import build_pin_model, HAND_FRAMES, load_description
    model = build_pin_model(load_description())
    idx = []
    for name in joint_names:
        if not model.existJointName(name):
            raise ValueError(f'joint {name!r} of the features is not in the robot model')
        idx.append(model.joints[model.getJointId(name)].idx_q)
    frames = tuple(model.getFrameId(HAND_FRAMES[h]) for h in HAND_ORDER)
    return model, model.createData(), np.array(idx), frames


def joint_names_of(feature_names: Sequence[str]) -> Tuple[str, ...]:
    """Return the joints of Talos feature names (``q:<joint>``, then the base and the wall); raise if not Talos."""
    joints = talos_joints(feature_names)
    if joints is None:
        raise ValueError('hand positions need Talos situation features (q:<joint>..., base pose, wall)')
    return joints


def has_posture(feature_names: Sequence[str]) -> bool:
    """Whether ``feature_names`` are Talos situation features (a posture the hands can be computed from)."""
    return talos_joints(feature_names) is not None


def hands_on_wall(features: ArrayLike, feature_names: Sequence[str]) -> np.ndarray:
    """Return ``[right X, right Z, left X, left Z]`` (m, wall coordinates) of one situation's feature vector."""
    import pinocchio as pin
    from mtmb_ros.sim.scene import Wall
    joints = joint_names_of(feature_names)
    model, data, idx, frames = _kinematics(joints)
    x = np.asarray(features, dtype=float).ravel()
    nj = len(joints)
    q = pin.neutral(model)
    q[idx] = x[:nj]
    base = x[nj:nj + 7]
    q[:3] = base[:3]
    quat = base[[4, 5, 6, 3]]                     # features: qw qx qy qz; Pinocchio: qx qy qz qw
    q[3:7] = quat / np.linalg.norm(quat)
    pin.framesForwardKinematics(model, data, q)
    wall = Wall(float(x[nj + 7]), float(x[nj + 8]))
    return np.concatenate([wall.to_wall(data.oMf[f].translation) for f in frames])
