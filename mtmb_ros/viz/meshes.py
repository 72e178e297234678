"""The robot's visuals as self-contained markers: each mesh's triangles, in its link's frame (no ROS).

A viewer on another machine has none of this machine's mesh files, so the robot is drawn from markers that
carry their geometry: a mesh visual of ``talos_reduced.urdf`` is a ``TRIANGLE_LIST`` whose points are the
vertices of its STL file's triangles (three a triangle), scaled by the URDF's ``scale``; a box, cylinder or
sphere visual is that primitive. Each marker is in the frame of its link (``frame_locked``: it follows the
link's ``/tf`` transform), posed at the visual's origin, so it is sent once and never again while the robot
moves. A mirrored mesh (a negative scale, the right limbs) has its triangles' winding reversed so that its
faces still point outwards.

:func:`robot_items` gives the items of the links a model has (an amputated link has none).
"""

from dataclasses import dataclass
from functools import lru_cache
import struct
from typing import Any, List, Optional, Sequence, Tuple

import numpy as np

from mtmb_ros.viz.markers import CUBE, CYLINDER, MESH, Quat, Rgba, robot_visuals, SPHERE, Vec3, Visual

TRIANGLES = 'triangles'         # the shape of a mesh visual once its triangles are loaded


@dataclass(frozen=True)
class MeshItem:
    """One visual as a marker in its link's frame: a primitive, or triangles (``points``: (3 n, 3), m)."""

    id: int                     # the visual's index in :func:`~mtmb_ros.viz.markers.robot_visuals`
    link: str                   # the frame it is in
    shape: str                  # TRIANGLES, CUBE, SPHERE or CYLINDER
    scale: Vec3                 # (1, 1, 1) for triangles (already scaled), else the primitive's size
    rgba: Rgba
    pos: Vec3
    quat: Quat
    points: Optional[np.ndarray] = None


def read_stl(path: str) -> np.ndarray:
    """Return the triangles of a binary or ASCII STL file as vertices, shape (3 n, 3), in the file's units."""
    with open(path, 'rb') as f:
        data = f.read()
    if len(data) >= 84:
        n = struct.unpack_from('<I', data, 80)[0]
        if len(data) == 84 + 50 * n:        # binary: a count and 50 bytes a triangle (normal, 3 vertices, attr)
            rec = np.frombuffer(data, dtype=np.dtype([('n', '<f4', 3), ('v', '<f4', (3, 3)), ('a', '<u2')]),
                                count=n, offset=84)
            return rec['v'].reshape(-1, 3).astype(float)
    words = data.decode('ascii', errors='replace').split()
    verts = [[float(w) for w in words[i + 1:i + 4]] for i, w in enumerate(words) if w == 'vertex']
    if not verts or len(verts) % 3:
        raise ValueError(f'{path}: not an STL file (binary or ASCII)')
    return np.array(verts, dtype=float)


@lru_cache(maxsize=64)
def _mesh_points(path: str, scale: Vec3) -> np.ndarray:
    pts = read_stl(path) * np.array(scale)
    if np.prod(scale) < 0:          # mirrored: keep the faces outwards
        pts = pts.reshape(-1, 3, 3)[:, [0, 2, 1]].reshape(-1, 3)
    pts.setflags(write=False)
    return pts


def mesh_item(index: int, v: Visual) -> MeshItem:
    """Return the :class:`MeshItem` of visual ``index`` (its triangles read and scaled, if it is a mesh)."""
    if v.shape == MESH:
        return MeshItem(index, v.link, TRIANGLES, (1.0, 1.0, 1.0), v.rgba, v.pos, v.quat, _mesh_points(v.mesh, v.scale))
    if v.shape not in (CUBE, SPHERE, CYLINDER):
        raise ValueError(f'visual {index} of {v.link}: unknown shape {v.shape!r}')
    return MeshItem(index, v.link, v.shape, v.scale, v.rgba, v.pos, v.quat)


def robot_items(model: Any, visuals: Optional[Sequence[Visual]] = None) -> Tuple[List[MeshItem], List[int]]:
    """Return (items of the visuals whose link is a body of ``model``, indexes of the others)."""
    visuals = robot_visuals() if visuals is None else tuple(visuals)
    shown, missing = [], []
    for i, v in enumerate(visuals):
        try:
            model.body(v.link)
        except KeyError:
            missing.append(i)
            continue
        shown.append(mesh_item(i, v))
    return shown, missing
