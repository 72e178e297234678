"""Self-collision check on the controller's model: spheres on five members, as inria_wbc's model collision check.

Each member (left leg, right leg, left arm with its gripper, right arm with its gripper, torso with head and
base) is a list of spheres fixed in the frame of a link's parent joint (``config/talos_collision_spheres.yaml``).
The model collides when two spheres of *different* members overlap (centre distance < sum of the radii). The
check is evaluated on the joint positions of the controller's undamaged model (in open loop: the position
targets it sends), so it flags what the controller commands (arms crossing, a hand driven into the body), not
what the damaged leg does. Sphere positions relative to each other do not depend on the floating base, so the
check runs on a fixed-base copy of the model.
"""

from dataclasses import dataclass
import os
from typing import Any, Dict, List, Optional, Tuple

import numpy as np
from numpy.typing import ArrayLike
import yaml

from .model import RobotDescription

MEMBERS = ('leg_left', 'leg_right', 'arm_left', 'arm_right', 'torso')


def default_spheres_path() -> str:
    """``config/talos_collision_spheres.yaml`` of the source tree (or of the installed share/mtmb_ros)."""
    here = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    path = os.path.join(here, 'config', 'talos_collision_spheres.yaml')
    if os.path.exists(path):
        return path
    from ament_index_python.packages import get_package_share_directory
    return os.path.join(get_package_share_directory('mtmb_ros'), 'config', 'talos_collision_spheres.yaml')


@dataclass(frozen=True)
class Sphere:
    """One sphere: its member, link, index within the link, offset (parent-joint frame) and radius."""

    member: str
    link: str
    index: int
    offset: Tuple[float, ...]
    radius: float

    def label(self) -> str:
        """Return ``link#index``."""
        return f'{self.link}#{self.index}'


def load_spheres(path: Optional[str] = None, radius_scale: float = 0.5) -> List[Sphere]:
    """Read the sphere file; ``radius_scale`` turns its fourth value into a radius (0.5: it is a diameter)."""
    with open(path or default_spheres_path()) as f:
        raw = yaml.safe_load(f)
    out: List[Sphere] = []
    for member, links in raw['members'].items():
        if member not in MEMBERS:
            raise ValueError(f'unknown collision member {member!r}; known: {MEMBERS}')
        for link, spheres in links.items():
            for i, s in enumerate(spheres):
                if len(s) != 4:
                    raise ValueError(f'{link}: a sphere is [x, y, z, diameter], got {s}')
                out.append(Sphere(member, link, i, tuple(float(v) for v in s[:3]), float(s[3]) * radius_scale))
    return out


class ModelSpheres:
    """Vectorised sphere check on the undamaged robot's kinematics.

    MuJoCo's kinematics, for speed: one C call and numpy views of every body pose, where a Pinocchio pass
    would need one Python call per joint pose.
    """

    def __init__(self, desc: RobotDescription, spheres: Optional[List[Sphere]] = None) -> None:
        import mujoco
        import pinocchio as pin
        self._mj = mujoco
        self.spheres = spheres if spheres is not None else load_spheres()
        self.model = _kinematic_model(desc)
        self.data = mujoco.MjData(self.model)
        m = self.model
        self._qadr = np.array([m.jnt_qposadr[m.joint(n).id] for n in desc.joint_names])
        self.data.qpos[3] = 1.0            # base at the origin, identity orientation
        # inria_wbc places a sphere in the frame of its link's parent joint; in MuJoCo that is the body the
        # joint moves (the gripper base links hang on arm_*_7 by a fixed joint: their spheres ride on arm_*_7).
        pm = pin.buildModelFromXML(desc.urdf_xml)
        bodies = []
        for s in self.spheres:
            if not pm.existFrame(s.link):
                raise ValueError(f'collision sphere on unknown link {s.link!r}')
            jid = pm.frames[pm.getFrameId(s.link)].parentJoint
            bodies.append(m.body(s.link).id if jid == 0 else int(m.jnt_bodyid[m.joint(pm.names[jid]).id]))
        self._body = np.array(bodies)
        self._offset = np.array([s.offset for s in self.spheres])
        member = np.array([MEMBERS.index(s.member) for s in self.spheres])
        radius = np.array([s.radius for s in self.spheres])
        # Squared contact distance per sphere pair; -1 for pairs of one member (never a collision).
        r2 = (radius[:, None] + radius[None, :]) ** 2
        r2[member[:, None] == member[None, :]] = -1.0
        self._r2 = r2
        # The two arms (each with its gripper) against each other only: the arm_spheres rule.
        arms = (member[:, None] == MEMBERS.index('arm_left')) & (member[None, :] == MEMBERS.index('arm_right'))
        self._arms = arms | arms.T
        # The arms' spheres alone (in sphere order), for the arm check once no other pair is looked for.
        self._arm_idx = np.flatnonzero(np.isin(member, [MEMBERS.index('arm_left'), MEMBERS.index('arm_right')]))
        sub = np.ix_(self._arm_idx, self._arm_idx)
        self._arm_r2 = np.where(self._arms[sub], r2[sub], -1.0)
        n = len(self.spheres)
        self.n_pairs = int((np.triu(r2, 1) > 0).sum())
        self._c = np.zeros((n, 3))
        self._d2 = np.zeros((n, n))

    def centres(self, q: ArrayLike) -> np.ndarray:
        """Return the sphere centres, base at the origin, for joint positions ``q`` (description order)."""
        d = self.data
        d.qpos[self._qadr] = q
        self._mj.mj_kinematics(self.model, d)
        R = d.xmat[self._body].reshape(-1, 3, 3)
        np.einsum('kij,kj->ki', R, self._offset, out=self._c)
        self._c += d.xpos[self._body]
        return self._c

    def first_collision(self, q: ArrayLike) -> Optional[Tuple[Sphere, Sphere]]:
        """Return the first overlapping pair of spheres ``(a, b)`` for joint positions ``q``, or None."""
        return self.collisions(q)[0]

    def collisions(self, q: ArrayLike) -> Tuple[Optional[Tuple[Sphere, Sphere]], Optional[Tuple[Sphere, Sphere]]]:
        """Return the first overlapping pair of any two members and the first of the two arms, each or None."""
        c = self.centres(q)
        sq = np.einsum('ki,ki->k', c, c)
        d2 = np.matmul(c, c.T, out=self._d2)
        d2 *= -2.0
        d2 += sq[:, None]
        d2 += sq[None, :]
        hits = d2 < self._r2
        hit = np.flatnonzero(hits)
        if hit.size == 0:
            return None, None
        arms = np.flatnonzero(hits & self._arms)
        return self._pair(hit[0]), (self._pair(arms[0]) if arms.size else None)

    def first_arm_collision(self, q: ArrayLike) -> Optional[Tuple[Sphere, Sphere]]:
        """Return the first overlapping pair of the two arms, as :meth:`collisions` does, from the arms alone."""
        c = self.centres(q)[self._arm_idx]
        diff = c[:, None, :] - c[None, :, :]
        hit = np.flatnonzero(np.einsum('ijk,ijk->ij', diff, diff) < self._arm_r2)
        if hit.size == 0:
            return None
        i, j = divmod(int(hit[0]), len(self._arm_idx))
        i, j = sorted((int(self._arm_idx[i]), int(self._arm_idx[j])))
        return self.spheres[i], self.spheres[j]

    def _pair(self, flat: int) -> Tuple[Sphere, Sphere]:
        i, j = divmod(int(flat), len(self.spheres))
        return self.spheres[min(i, j)], self.spheres[max(i, j)]

    def describe(self, pair: Tuple[Sphere, Sphere]) -> str:
        """``'member:link#i - member:link#j'`` for a pair returned by :meth:`first_collision`."""
        a, b = pair
        return f'{a.member}:{a.label()} - {b.member}:{b.label()}'


_KINEMATIC: Dict[int, Any] = {}


def _kinematic_model(desc: RobotDescription) -> Any:
    """Return the undamaged robot as a MuJoCo model (kinematics only; compiled once per process)."""
    key = id(desc)
    if key not in _KINEMATIC:
        from mtmb_ros.robot.model import build_mj_spec
        _KINEMATIC[key] = build_mj_spec(desc).compile()
    return _KINEMATIC[key]
