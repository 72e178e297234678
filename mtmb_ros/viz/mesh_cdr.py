"""The CDR bytes of the robot's mesh ``visualization_msgs/MarkerArray``, written directly (no ROS).

The triangles of the whole robot are about 477 000 points: a message built of as many ``geometry_msgs/Point``
objects would take seconds and hundreds of MB, so the sim node publishes these bytes as a serialized message.
They are the message's XCDR1 little-endian encoding, as ROS 2's Fast DDS writes it: a 4-byte encapsulation
header, then each field in order, every primitive aligned to its size (at most 8) from the end of the header;
a string is a ``uint32`` length (with its NUL) and its bytes and NUL; a sequence a ``uint32`` count and its
elements. A triangle list's points are written at once from its vertex array.
"""

import struct
from typing import List, Optional, Sequence

import numpy as np

from mtmb_ros.viz.meshes import CUBE, CYLINDER, MeshItem, SPHERE, TRIANGLES

# visualization_msgs/Marker's constants.
MARKER_TYPES = {CUBE: 1, SPHERE: 2, CYLINDER: 3, TRIANGLES: 11}
ADD, DELETE = 0, 2
HEADER = b'\x00\x01\x00\x00'        # CDR, little endian


class Writer:
    """An XCDR1 little-endian buffer."""

    def __init__(self) -> None:
        self.parts: List[bytes] = []
        self.size = 0               # bytes after the encapsulation header

    def _put(self, b: bytes) -> None:
        self.parts.append(b)
        self.size += len(b)

    def align(self, n: int) -> None:
        """Pad to a multiple of ``n`` bytes."""
        pad = -self.size % n
        if pad:
            self._put(b'\x00' * pad)

    def prim(self, fmt: str, *values: float) -> None:
        """Write ``values`` of one struct format letter (aligned to its size)."""
        self.align(struct.calcsize(fmt))
        self._put(struct.pack('<' + fmt * len(values), *values))

    def string(self, s: str) -> None:
        """Write a string."""
        b = s.encode() + b'\x00'
        self.prim('I', len(b))
        self._put(b)

    def doubles(self, a: np.ndarray) -> None:
        """Write the float64 values of ``a`` (aligned to 8)."""
        self.align(8)
        self._put(np.ascontiguousarray(a, dtype='<f8').tobytes())

    def bytes(self) -> bytes:
        """Return the encoded message, header first."""
        return HEADER + b''.join(self.parts)


def _header(w: Writer, stamp_ns: int, frame: str) -> None:
    sec, nsec = divmod(int(stamp_ns), 1_000_000_000)
    w.prim('i', sec)
    w.prim('I', nsec)
    w.string(frame)


def _marker(w: Writer, stamp_ns: int, frame: str, ns: str, mid: int, mtype: int, action: int,
            pos: Sequence[float], quat: Sequence[float], scale: Sequence[float], rgba: Sequence[float],
            frame_locked: bool, points: Optional[np.ndarray]) -> None:
    _header(w, stamp_ns, frame)
    w.string(ns)
    w.prim('i', mid)
    w.prim('i', mtype)
    w.prim('i', action)
    w.prim('d', *pos)
    w.prim('d', quat[1], quat[2], quat[3], quat[0])     # geometry_msgs/Quaternion is x, y, z, w
    w.prim('d', *scale)
    w.prim('f', *rgba)
    w.prim('i', 0)          # lifetime: forever
    w.prim('I', 0)
    w.prim('B', int(frame_locked))
    if points is None:
        w.prim('I', 0)
    else:
        w.prim('I', len(points))
        w.doubles(points)
    w.prim('I', 0)          # colors
    w.string('')            # texture_resource
    _header(w, 0, '')       # texture (sensor_msgs/CompressedImage): header, format, data
    w.string('')
    w.prim('I', 0)
    w.prim('I', 0)          # uv_coordinates
    w.string('')            # text
    w.string('')            # mesh_resource
    w.string('')            # mesh_file: filename, data
    w.prim('I', 0)
    w.prim('B', 0)          # mesh_use_embedded_materials


def mesh_array(items: Sequence[MeshItem], missing: Sequence[int], stamp_ns: int, ns: str = 'robot') -> bytes:
    """Return the MarkerArray: a DELETE per ``missing`` visual, then each item in its link's frame, frame-locked."""
    w = Writer()
    w.prim('I', len(missing) + len(items))
    zero3, ident = (0.0, 0.0, 0.0), (1.0, 0.0, 0.0, 0.0)
    for i in missing:
        _marker(w, stamp_ns, '', ns, i, 0, DELETE, zero3, ident, zero3, (0.0,) * 4, False, None)
    for it in items:
        _marker(w, stamp_ns, it.link, ns, it.id, MARKER_TYPES[it.shape], ADD, it.pos, it.quat, it.scale, it.rgba,
                True, it.points)
    return w.bytes()
