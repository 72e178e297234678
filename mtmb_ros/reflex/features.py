"""The situation features of the reflex: what the robot knows online, at the fault.

Talos: the joint positions and the base pose (x y z qw qx qy qz) at the fault time, and the wall's distance
(m) and angle (rad) in the robot's start frame. The fault itself (which joint, which kind) is left out: the
robot does not know it when it must react. The analytic test family has no posture; its stand-in is what a
robot could observe there (its reach margins and hand offsets), never the hidden safe zones.
"""

from typing import List, Optional, Sequence, Tuple, TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike

if TYPE_CHECKING:
    from mtmb_ros.qd.analytic import AnalyticFamily
    from mtmb_ros.scenario.situation import Situation

BASE_NAMES = ('base_x', 'base_y', 'base_z', 'base_qw', 'base_qx', 'base_qy', 'base_qz')
WALL_NAMES = ('wall_distance', 'wall_angle')
ANALYTIC_NAMES = ('margin_x', 'margin_z', 'offset_right_x', 'offset_right_z', 'offset_left_x', 'offset_left_z')


def talos_names(joint_names: Sequence[str]) -> List[str]:
    """Return the feature names of a Talos situation whose joints are ``joint_names`` (description order)."""
    return [f'q:{j}' for j in joint_names] + list(BASE_NAMES) + list(WALL_NAMES)


def talos_features(q: ArrayLike, base_pose: ArrayLike, wall_distance: float, wall_angle: float) -> np.ndarray:
    """Return the feature vector of a Talos situation (the order of :func:`talos_names`)."""
    q = np.asarray(q, dtype=float).ravel()
    base = np.asarray(base_pose, dtype=float).ravel()
    if base.size != len(BASE_NAMES):
        raise ValueError(f'base pose has {len(BASE_NAMES)} values (x y z qw qx qy qz), got {base.size}')
    return np.concatenate([q, base, [float(wall_distance), float(wall_angle)]])


def situation_features(situation: 'Situation') -> np.ndarray:
    """Return the features of a prepared :class:`~mtmb_ros.scenario.situation.Situation` (snapshot set)."""
    snap = situation.snapshot
    if snap is None:
        raise ValueError(f'situation {situation.id} is not prepared (no fault-time snapshot)')
    st = snap.robot
    return talos_features(st.q, st.base_qpos, situation.wall.distance, situation.wall.angle)


def analytic_features(family: 'AnalyticFamily', situation: int) -> np.ndarray:
    """Return the observable features of situation ``situation`` of an analytic family."""
    p = family.situation(int(situation))
    return np.concatenate([p['margin'], p['offset']['right'], p['offset']['left']]).astype(float)


def talos_joints(names: Sequence[str]) -> Optional[Tuple[str, ...]]:
    """Return the joints of Talos feature names (``q:<joint>``..., base pose, wall), or None if they are not Talos's."""
    names = list(names)
    tail = list(BASE_NAMES) + list(WALL_NAMES)
    if len(names) <= len(tail) or names[-len(tail):] != tail or not all(n.startswith('q:') for n in names[:-len(tail)]):
        return None
    return tuple(n[2:] for n in names[:-len(tail)])


def check(features: ArrayLike, names: Sequence[str], given_names: Optional[Sequence[str]] = None) -> np.ndarray:
    """Return ``features`` as a finite float vector of ``len(names)`` values, or raise ``ValueError`` saying why.

    ``given_names``, when not empty, must be ``names`` (a request built for another model's features).
    """
    try:
        x = np.asarray(features, dtype=float).ravel()
    except (TypeError, ValueError):
        raise ValueError('features are not numeric') from None
    if given_names and list(given_names) != list(names):
        pairs = enumerate(zip(given_names, names))
        diff = next((i for i, (a, b) in pairs if a != b), min(len(given_names), len(names)))
        raise ValueError(f'feature names differ from the model\'s at index {diff} (the model has {len(names)}: '
                         f'{", ".join(names[:3])}, ...)')
    if x.size != len(names):
        raise ValueError(f'the model expects {len(names)} features ({", ".join(names[:3])}, ...), got {x.size}')
    if not np.isfinite(x).all():
        bad = [names[i] for i in np.flatnonzero(~np.isfinite(x))[:3]]
        raise ValueError(f'features have NaN or infinite values ({", ".join(bad)})')
    return x


def check_talos(x: np.ndarray, names: Sequence[str]) -> np.ndarray:
    """Return ``x`` if it is a situation a robot can be in, else raise ``ValueError`` saying why.

    Only Talos features (:func:`talos_joints`) are checked: a base orientation that is a rotation (a non-zero
    quaternion) and a wall the robot can face (:class:`~mtmb_ros.sim.scene.Wall`).
    """
    if talos_joints(names) is None:
        return x
    if np.linalg.norm(x[-6:-2]) < 1e-6:
        raise ValueError('the base orientation (qw qx qy qz) is zero, not a rotation')
    from mtmb_ros.sim.scene import Wall
    try:
        Wall(float(x[-2]), float(x[-1]))
    except ValueError as e:
        raise ValueError(f'wall_distance {x[-2]:g} m: not a wall the robot can face ({e})') from None
    return x


def from_request(names: Sequence[str], posture_q: Sequence[float], base_pose: Sequence[float],
                 wall_distance: float, wall_angle: float, features: Sequence[float] = (),
                 feature_names: Sequence[str] = ()) -> np.ndarray:
    """Return the checked feature vector of a request: ``features`` if given, else the Talos fields.

    Raises ``ValueError`` naming the problem (empty request, wrong sizes, NaN, names of another model, a base
    orientation or a wall no robot can have).
    """
    if len(features):
        return check_talos(check(features, names, feature_names), names)
    if feature_names:
        raise ValueError('feature_names given without features')
    if not len(posture_q):
        raise ValueError('empty situation: give posture_q, base_pose and the wall, or features')
    try:
        x = talos_features(posture_q, base_pose, wall_distance, wall_angle)
    except (TypeError, ValueError) as e:
        raise ValueError(str(e)) from None
    return check_talos(check(x, names), names)
