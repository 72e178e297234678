"""Markers of a simulated scene for a 3-D viewer: the robot's URDF visuals, the wall and the hand targets (no ROS).

The robot's visuals: :func:`robot_visuals` reads every ``<visual>`` of ``talos_reduced.urdf`` (its mesh file,
resolved as :mod:`mtmb_ros.robot.model` finds the description: a ``package://example-robot-data/...`` URI is
a file of the example-robot-data wheel; the URDF's scale and material colour; a box, cylinder or sphere is
that primitive). :mod:`mtmb_ros.viz.meshes` makes self-contained markers of them in their links' frames, which
``/tf`` moves (:mod:`mtmb_ros.viz.tf_tree`).

The scene around the robot, per frame, in the fixed frame :data:`FRAME` (MuJoCo's world):

- the wall (namespace ``wall``, id 0): a cube of the wall geom's size at the geom's pose;
- the hand targets of the task (namespace ``targets``, id 0 right, 1 left): spheres where the controller aims.

:class:`SceneMarkers` gives, for one compiled model, the markers shown and those to delete (the target of a
hand the task does not use), and the world poses of the shown ones, computed on a copy of the simulator's
data (its own arrays are never written). :func:`next_frame_step` spaces the frames at a viewer rate of
simulated time; :class:`Timeline` stamps them on a time that never goes back across episodes. The sim node
turns all this into ROS messages (:mod:`mtmb_ros.nodes.viewer`).
"""

from dataclasses import dataclass
from functools import lru_cache
import math
import os
from typing import Any, Dict, List, Mapping, Optional, Sequence, Tuple
import xml.etree.ElementTree as ET

import numpy as np
from numpy.typing import ArrayLike

from mtmb_ros.robot.model import talos_data_dir
from mtmb_ros.viz.render import TARGET_RGBA, WALL_RGBA

FRAME = 'world'
MESH, CUBE, SPHERE, CYLINDER = 'mesh', 'cube', 'sphere', 'cylinder'
ROBOT_NS, WALL_NS, TARGET_NS = 'robot', 'wall', 'targets'
TARGET_IDS = {'right': 0, 'left': 1}
TARGET_DIAMETER = 0.06          # m
DEFAULT_RGBA = (0.7, 0.7, 0.7, 1.0)   # a visual without a material colour
IDENTITY = (1.0, 0.0, 0.0, 0.0)
Rgba = Tuple[float, float, float, float]
Vec3 = Tuple[float, float, float]
Quat = Tuple[float, float, float, float]


@dataclass(frozen=True)
class Visual:
    """One ``<visual>`` of a URDF link."""

    link: str
    shape: str              # MESH, CUBE, SPHERE or CYLINDER
    mesh: str               # absolute path of the mesh file ('' for a primitive)
    scale: Vec3             # the mesh's scale, or the primitive's size (m: box sides, diameters, length)
    rgba: Rgba
    pos: Vec3               # origin of the visual in the link frame
    quat: Quat              # its orientation (w, x, y, z)


@dataclass(frozen=True)
class Item:
    """A marker of the scene: what a viewer draws (its pose comes per frame)."""

    ns: str
    id: int
    shape: str              # CUBE, SPHERE or CYLINDER
    scale: Vec3
    rgba: Rgba


def resolve_mesh(filename: str, urdf_dir: str, package_dirs: Optional[Mapping[str, str]] = None) -> str:
    """Return the absolute path of a URDF mesh ``filename`` (``package://``, ``file://``, absolute or relative).

    ``package://NAME/REST`` is ``REST`` under the folder of package NAME in ``package_dirs`` (default: the
    example-robot-data share folder, where ``talos_data`` is); a relative path is relative to the URDF's folder.
    """
    if filename.startswith('package://'):
        name, _, rest = filename[len('package://'):].partition('/')
        dirs = package_dirs if package_dirs is not None else {'example-robot-data': _robot_data_share()}
        if name not in dirs:
            raise ValueError(f'{filename}: unknown package {name!r} (known: {sorted(dirs)})')
        return os.path.normpath(os.path.join(dirs[name], rest))
    if filename.startswith('file://'):
        filename = filename[len('file://'):]
    return os.path.normpath(os.path.join(urdf_dir, filename))


def _robot_data_share() -> str:
    """Return example-robot-data's share folder (``.../share/example-robot-data``, parent of ``robots/``)."""
    return os.path.dirname(os.path.dirname(talos_data_dir()))


def rpy_quat(rpy: Sequence[float]) -> Quat:
    """Return the quaternion (w, x, y, z) of URDF roll-pitch-yaw angles (R = Rz(yaw) Ry(pitch) Rx(roll))."""
    r, p, y = (0.5 * float(a) for a in rpy)
    cr, sr, cp, sp, cy, sy = math.cos(r), math.sin(r), math.cos(p), math.sin(p), math.cos(y), math.sin(y)
    return (cr * cp * cy + sr * sp * sy, sr * cp * cy - cr * sp * sy, cr * sp * cy + sr * cp * sy,
            cr * cp * sy - sr * sp * cy)


def _floats(text: Optional[str], default: Sequence[float]) -> Tuple[float, ...]:
    return tuple(float(v) for v in text.split()) if text else tuple(float(v) for v in default)


def _vec3(v: Sequence[float]) -> Vec3:
    return float(v[0]), float(v[1]), float(v[2])


def _rgba(v: Sequence[float]) -> Rgba:
    return float(v[0]), float(v[1]), float(v[2]), float(v[3]) if len(v) > 3 else 1.0


def _visual(link: str, vis: Any, materials: Mapping[str, Rgba], urdf_dir: str) -> Optional[Visual]:
    """Return the :class:`Visual` of one ``<visual>`` element (None if it has no known geometry)."""
    origin = vis.find('origin')
    pos = _floats(origin.get('xyz') if origin is not None else None, (0, 0, 0))
    quat = rpy_quat(_floats(origin.get('rpy') if origin is not None else None, (0, 0, 0)))
    rgba: Rgba = DEFAULT_RGBA
    mat = vis.find('material')
    if mat is not None:
        color = mat.find('color')
        if color is not None:
            rgba = _rgba(_floats(color.get('rgba'), DEFAULT_RGBA))
        else:
            rgba = materials.get(mat.get('name', ''), DEFAULT_RGBA)
    geom = vis.find('geometry')
    if geom is None:
        return None
    for g in geom:
        if g.tag == 'mesh':
            path = resolve_mesh(g.get('filename', ''), urdf_dir)
            shape, scale, mesh = MESH, _floats(g.get('scale'), (1, 1, 1)), path
        elif g.tag == 'box':
            shape, scale, mesh = CUBE, _floats(g.get('size'), (0, 0, 0)), ''
        elif g.tag == 'cylinder':
            d, length = 2 * float(g.get('radius', 0)), float(g.get('length', 0))
            shape, scale, mesh = CYLINDER, (d, d, length), ''
        elif g.tag == 'sphere':
            d = 2 * float(g.get('radius', 0))
            shape, scale, mesh = SPHERE, (d, d, d), ''
        else:
            continue
        return Visual(link, shape, mesh, _vec3(scale), rgba, _vec3(pos), quat)
    return None


@lru_cache(maxsize=4)
def robot_visuals(urdf_path: Optional[str] = None) -> Tuple[Visual, ...]:
    """Return the visuals of the links of a URDF (default: example-robot-data's ``talos_reduced.urdf``), in order."""
    path = urdf_path or os.path.join(talos_data_dir(), 'robots', 'talos_reduced.urdf')
    root = ET.parse(path).getroot()
    materials: Dict[str, Rgba] = {}
    for m in root.findall('material'):
        color = m.find('color')
        if color is not None and m.get('name'):
            materials[m.get('name', '')] = _rgba(_floats(color.get('rgba'), DEFAULT_RGBA))
    out = []
    for link in root.iter('link'):
        for vis in link.findall('visual'):
            v = _visual(link.get('name', ''), vis, materials, os.path.dirname(os.path.abspath(path)))
            if v is not None:
                out.append(v)
    return tuple(out)


def quat_mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Return the products ``a * b`` of quaternions (w, x, y, z) along the last axis."""
    aw, ax, ay, az = np.moveaxis(a, -1, 0)
    bw, bx, by, bz = np.moveaxis(b, -1, 0)
    return np.stack([aw * bw - ax * bx - ay * by - az * bz, aw * bx + ax * bw + ay * bz - az * by,
                     aw * by - ax * bz + ay * bw + az * bx, aw * bz + ax * by - ay * bx + az * bw], axis=-1)


def next_frame_step(k: int, rate: float, dt: float) -> int:
    """Return the first control step after ``k`` that gets a frame at ``rate`` Hz of simulated time.

    Frame n is at step ceil(n / (rate dt)) from the episode's start (at most one a step): the frames keep the
    rate on average, also when 1 / rate is not a whole number of control periods.
    """
    per = rate * dt                     # frames per control period
    n = math.floor(k * per + 1e-9) + 1
    step = math.ceil(n / per - 1e-9)
    while step <= k:
        n += 1
        step = math.ceil(n / per - 1e-9)
    return step


class SceneMarkers:
    """The markers of the scene of one compiled MuJoCo model around the robot: its wall and the hand targets."""

    def __init__(self, model: Any) -> None:
        import mujoco
        self._mj = mujoco
        self.model = model
        self._data = mujoco.MjData(model)       # the wall's pose is computed here
        self._wall = model.geom('wall').id

    def items(self, targets: Mapping[str, ArrayLike]) -> Tuple[List[Item], List[Item]]:
        """Return (shown, deleted) markers for hand ``targets`` ({'right': p, ...}) and the wall as placed now.

        The shown markers are the wall and each target, in the order of :meth:`poses`.
        """
        size = _vec3(2 * self.model.geom_size[self._wall])
        shown: List[Item] = [Item(WALL_NS, 0, CUBE, size, WALL_RGBA)]
        deleted: List[Item] = []
        d = TARGET_DIAMETER
        for hand, i in TARGET_IDS.items():
            item = Item(TARGET_NS, i, SPHERE, (d, d, d), TARGET_RGBA)
            (shown if hand in targets else deleted).append(item)
        return shown, deleted

    def poses(self, data: Any, targets: Mapping[str, ArrayLike]) -> np.ndarray:
        """Return the world pose of each shown marker at ``data``'s state: rows of x, y, z, qw, qx, qy, qz.

        ``data`` is the simulator's ``MjData`` (only read): its mocap poses are copied into this object's own
        data, whose kinematics give the wall's pose.
        """
        mj, m, d = self._mj, self.model, self._data
        d.qpos[:] = data.qpos
        d.mocap_pos[:] = data.mocap_pos
        d.mocap_quat[:] = data.mocap_quat
        mj.mj_kinematics(m, d)
        out = np.empty((1 + sum(1 for h in TARGET_IDS if h in targets), 7))
        out[0, :3] = d.geom_xpos[self._wall]
        mj.mju_mat2Quat(out[0, 3:], d.geom_xmat[self._wall])
        k = 1
        for hand in TARGET_IDS:
            if hand in targets:
                out[k, :3] = targets[hand]
                out[k, 3:] = IDENTITY
                k += 1
        return out


class Timeline:
    """Viewer stamps that never go back: simulated time, shifted at an episode's start if it would go back.

    Every episode starts at its fault time, so the simulated time of a run of episodes goes back at each start.
    The viewer's stamps are ``t + offset``: at :meth:`begin` of a frame sequence whose first frame would not
    come after the last stamp given, the offset grows so that it comes ``gap`` s after it. Within an episode
    the offset is constant: the gaps between its stamps are those of simulated time.
    """

    def __init__(self) -> None:
        self.offset = 0.0
        self.last = -math.inf

    def begin(self, t: float, gap: float) -> None:
        """Start frames at simulated time ``t``, ``gap`` s after the last stamp if they would not come later."""
        if t + self.offset <= self.last:
            self.offset = self.last + gap - t

    def stamp(self, t: float) -> float:
        """Return the stamp of the frame at simulated time ``t``."""
        s = t + self.offset
        self.last = max(self.last, s)
        return s
