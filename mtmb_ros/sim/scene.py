"""Floor and wall: the geometry of the scene and the wall's own 2-D coordinates (X along it, Z up).

The wall is D-Reflex's: a box (length x thickness x height, 5 x 0.05 x 2 m) whose centre is at
(d sin a, -d cos a, 1.1) in the robot's start frame, turned by a about the vertical, so that a = 0 puts it
parallel to the robot's sagittal plane on its right. Wall coordinates of a point p: X = (p - c) . t along the
wall (t = (cos a, sin a, 0)), Z = p_z (height above the floor). Commands and reached contacts are both given
in these coordinates; the controller's target lies ``target_offset`` in front of the wall's mid-plane.
"""

from dataclasses import dataclass
import math
from typing import Any, Sequence, Tuple, Union

import numpy as np
from numpy.typing import ArrayLike


#: The farthest wall a scene takes (m): far beyond any reach, short of where MuJoCo's extents and contact
#: tests lose their precision (a wall 1e308 m away is finite, and no scene).
MAX_WALL_DISTANCE = 100.0


@dataclass(frozen=True)
class Wall:
    """A wall at ``distance`` (m) and ``angle`` (rad) from the robot's start frame."""

    distance: float
    angle: float
    size: Tuple[float, float, float] = (5.0, 0.05, 2.0)       # length (along t), thickness (along n), height
    center_z: float = 1.1

    def __post_init__(self) -> None:
        vals = (self.distance, self.angle, self.center_z) + tuple(self.size)
        if not all(math.isfinite(v) for v in vals):
            raise ValueError(f'wall parameters must be finite, got {self}')
        if not self.size[1] / 2 < self.distance <= MAX_WALL_DISTANCE or any(s <= 0 for s in self.size):
            raise ValueError(f'impossible wall: distance {self.distance} m with size {self.size}')
        if self.center_z - self.size[2] / 2 < 0:
            raise ValueError(f'impossible wall: it goes below the floor ({self.center_z} m, height {self.size[2]})')

    @property
    def center(self) -> np.ndarray:
        return np.array([self.distance * math.sin(self.angle), -self.distance * math.cos(self.angle),
                         self.center_z])

    @property
    def tangent(self) -> np.ndarray:
        """Return the unit vector along the wall (its X axis)."""
        return np.array([math.cos(self.angle), math.sin(self.angle), 0.0])

    @property
    def normal(self) -> np.ndarray:
        """Return the unit normal of the wall's face that looks at the robot."""
        return np.array([-math.sin(self.angle), math.cos(self.angle), 0.0])

    @property
    def quat_wxyz(self) -> np.ndarray:
        return np.array([math.cos(self.angle / 2), 0.0, 0.0, math.sin(self.angle / 2)])

    def to_world(self, x: float, z: float, offset: float = 0.0) -> np.ndarray:
        """World point at wall coordinates (x, z), ``offset`` m in front of the mid-plane toward the robot."""
        c = self.center
        p = c + x * self.tangent + offset * self.normal
        p[2] = z
        return p

    def to_wall(self, p: ArrayLike) -> np.ndarray:
        """Wall coordinates (X, Z) of world point(s) ``p`` (..., 3)."""
        p = np.asarray(p, dtype=float)
        x = (p[..., :2] - self.center[:2]) @ self.tangent[:2]
        return np.stack([x, p[..., 2]], axis=-1)

    def distance_to_face(self, p: ArrayLike) -> Union[float, np.ndarray]:
        """Signed distance of world point(s) to the wall's robot-side face (> 0 on the robot's side)."""
        p = np.asarray(p, dtype=float)
        return (p[..., :2] - self.center[:2]) @ self.normal[:2] - self.size[1] / 2


def add_floor_and_wall(spec: Any, friction: Sequence[float] = (1.0, 0.005, 0.0001),
                       solref: Sequence[float] = (0.02, 1.0)) -> Any:
    """Add the floor plane and a wall box (placed later with :func:`place_wall`) to a Talos ``MjSpec``."""
    import mujoco
    world = spec.worldbody
    floor = world.add_geom(name='floor', type=mujoco.mjtGeom.mjGEOM_PLANE, size=[0, 0, 0.05])
    floor.friction = list(friction)
    floor.solref = list(solref)
    # The wall hangs on a mocap body: moved per situation through data.mocap_pos / mocap_quat.
    body = world.add_body(name='wall_body', mocap=True, pos=[0, -10.0, 1.1])
    wall = body.add_geom(name='wall', type=mujoco.mjtGeom.mjGEOM_BOX, size=[2.5, 0.025, 1.0])
    wall.friction = list(friction)
    wall.solref = list(solref)
    return spec


def place_wall(model: Any, data: Any, wall: Wall) -> None:
    """Move the wall of a compiled model to ``wall`` (its size too); takes effect at the next ``mj_forward``."""
    gid = model.geom('wall').id
    model.geom_size[gid] = np.asarray(wall.size) / 2
    model.geom_rbound[gid] = 0.5 * float(np.linalg.norm(wall.size))
    model.geom_aabb[gid] = np.concatenate([np.zeros(3), np.asarray(wall.size) / 2])
    mocap = model.body_mocapid[model.body('wall_body').id]
    data.mocap_pos[mocap] = wall.center
    data.mocap_quat[mocap] = wall.quat_wxyz
