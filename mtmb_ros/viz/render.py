"""Render a recorded episode: snapshots (PNG) at the fault, the first wall contact and the end, and a video (MP4).

What is drawn: the robot (its collision geometry: the URDF's meshes and box feet), the wall (translucent blue),
the commanded target of each hand (green sphere, where the controller aims, in front of the wall), each
reached contact (blue: right hand, orange: left) with its 20 cm behaviour cell on the wall face, from the
moment of the contact, and over the last 0.4 s the bodies or geoms named by the stop event (red) with red
spheres at their contacts (over the last half of an episode shorter than 0.8 s). Time, status and command
are written on every frame.

The video has :func:`mtmb_ros.viz.record.expected_frames` frames: one every 1/fps s of simulated time from the
fault to the end of the episode (``imageio`` with the ffmpeg that ``imageio-ffmpeg`` ships, H.264).
"""

import json
import math
import os
import time
from typing import Any, Callable, Container, Dict, List, Optional, Tuple, TypedDict

import numpy as np

from mtmb_ros.scenario.result import OutcomeJson, TIMEOUT
from mtmb_ros.scenario.situation import SituationMeta
from mtmb_ros.viz import gl
from mtmb_ros.viz.record import END, expected_frames, Instant, Recording, stop_event, stop_names

ROBOT_RGBA = (0.78, 0.78, 0.80, 1.0)
WALL_RGBA = (0.45, 0.62, 0.92, 0.45)
FLOOR_RGBA = (0.93, 0.93, 0.90, 1.0)
STOP_RGBA = (0.92, 0.12, 0.08, 1.0)
TARGET_RGBA = (0.10, 0.80, 0.20, 0.9)
HAND_RGBA = {'right': (0.12, 0.35, 0.95, 1.0), 'left': (1.0, 0.55, 0.05, 1.0)}
HIGHLIGHT_WINDOW = 0.4      # s before the end during which the stop bodies are highlighted


def parse_size(text: str) -> Tuple[int, int]:
    """'640x480' -> (640, 480); both even (H.264) and at least 16."""
    try:
        w, h = (int(v) for v in str(text).lower().split('x'))
    except ValueError:
        raise ValueError(f'size must be WIDTHxHEIGHT, e.g. 640x480, got {text!r}') from None
    if w < 16 or h < 16 or w % 2 or h % 2 or w > 4096 or h > 4096:
        raise ValueError(f'size {w}x{h}: width and height must be even, in 16..4096')
    return w, h


def _rotation_z(angle: float) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


class EpisodeScene:
    """A recording's model prepared for drawing (colours, camera) and its per-frame decorations."""

    def __init__(self, rec: Recording, width: int, height: int, backend: Optional[str] = None) -> None:
        import mujoco
        self._mj = mujoco
        self.rec = rec
        m = self.model = rec.model
        self.data = mujoco.MjData(m)
        self.data.mocap_pos[:] = rec.mocap_pos
        self.data.mocap_quat[:] = rec.mocap_quat
        robot = np.array([m.body_rootid[m.geom_bodyid[g]] != 0 for g in range(m.ngeom)])
        m.geom_rgba[robot] = ROBOT_RGBA
        self._wall = m.geom('wall').id
        m.geom_rgba[self._wall] = WALL_RGBA
        m.geom_rgba[m.geom('floor').id] = FLOOR_RGBA
        self.base_rgba = m.geom_rgba.copy()
        m.vis.headlight.ambient[:] = 0.35
        m.vis.headlight.diffuse[:] = 0.55
        m.vis.rgba.haze[:] = (0.85, 0.88, 0.92, 1.0)
        bodies, geoms = stop_names(rec.result, m)
        self.stop_bodies, self.stop_geoms = set(bodies), set(geoms)
        self.stop_geom_ids = sorted(set(geoms) | {g for g in range(m.ngeom) if m.geom_bodyid[g] in self.stop_bodies})
        self.stop_text = stop_event(rec.result)
        self.renderer = gl.OffscreenRenderer(m, width, height, backend)
        self._place_camera()

    def _place_camera(self) -> None:
        """Look at the robot and the wall obliquely from the robot's side of the wall, a little from above."""
        wall = self.rec.situation.wall
        n, t = wall.normal, wall.tangent
        if t[0] < 0:
            t = -t
        base = self.rec.snapshots[0].qpos[:3]
        near = wall.to_world(float((base - wall.center) @ wall.tangent), 0.9, wall.size[1] / 2)
        cam = self.renderer.camera
        cam.lookat[:] = [(base[0] + near[0]) / 2, (base[1] + near[1]) / 2, 0.75]
        u = 0.55 * n + t
        cam.azimuth = math.degrees(math.atan2(-u[1], -u[0]))
        cam.elevation = -24.0
        cam.distance = 3.0

    def set_state(self, qpos: np.ndarray) -> None:
        mj, d = self._mj, self.data
        d.qpos[:] = qpos
        d.qvel[:] = 0
        mj.mj_forward(self.model, d)

    def stop_contacts(self) -> List[np.ndarray]:
        """World positions of the current contacts that involve a stop body or geom."""
        d = self.data
        out = []
        for k in range(d.ncon):
            g1, g2 = d.contact.geom1[k], d.contact.geom2[k]
            if {g1, g2} & set(self.stop_geom_ids):
                out.append(d.contact.pos[k].copy())
        return out

    def decorate(self, t: float, highlight: bool) -> Callable[[Any], None]:
        """Return the scene decoration (a function of the scene) of the frame at time ``t``."""
        mj, rec = self._mj, self.rec
        wall = rec.situation.wall
        rot = _rotation_z(wall.angle)
        behavior = rec.behavior
        cs = behavior.cell_size
        contacts = self.stop_contacts() if highlight else []

        def add(scene: Any) -> None:
            for p in rec.targets.values():
                gl.add_geom(scene, mj.mjtGeom.mjGEOM_SPHERE, [0.035, 0, 0], p, TARGET_RGBA)
            for h, p in rec.reached.items():
                if t + 1e-9 < rec.touch_times.get(h, math.inf):
                    continue
                gl.add_geom(scene, mj.mjtGeom.mjGEOM_SPHERE, [0.03, 0, 0], p + 0.01 * wall.normal, HAND_RGBA[h])
                x, z = wall.to_wall(p)
                cx, cz = behavior.centre(x, z)
                centre = wall.to_world(cx, cz, wall.size[1] / 2 + 0.004)
                rgba = HAND_RGBA[h][:3] + (0.45,)
                gl.add_geom(scene, mj.mjtGeom.mjGEOM_BOX, [cs / 2, 0.003, cs / 2], centre, rgba, rot)
            for p in contacts:
                gl.add_geom(scene, mj.mjtGeom.mjGEOM_SPHERE, [0.045, 0, 0], p, STOP_RGBA[:3] + (0.7,))
        return add

    def overlays(self, t: float, end: bool) -> List[gl.Overlay]:
        mj, r = self._mj, self.rec.result
        cmd = ' '.join(f'{h[0].upper()}: X={r.command[2 * i]:.2f} Z={r.command[2 * i + 1]:.2f}'
                       for i, h in enumerate(('right', 'left')[:len(r.command) // 2]))
        left = 'time\nstatus\ncommand'
        state = f'{r.status} at {r.fitness:.3f} s' if end else f'running (ends: {r.status} at {r.fitness:.3f} s)'
        right = f'{t:.3f} s (fault at {self.rec.situation.fault_time:.1f} s)\n{state}\n{cmd}'
        out = [(mj.mjtGridPos.mjGRID_TOPLEFT, left, right)]
        note = self.stop_text if end and self.stop_text else ''
        if end and not note and r.status == TIMEOUT:
            note = f'saved: no stop event before {r.fitness:.1f} s'
        if note:
            out.append((mj.mjtGridPos.mjGRID_BOTTOMLEFT, 'stop', note[:110]))
        return out

    def image(self, instant: Instant, end: Optional[bool] = None, text: bool = True) -> np.ndarray:
        """Render the robot at ``instant``; ``end`` (default: whether it is the end) writes the final status.

        ``text=False`` leaves the time, status and command off the image.
        """
        t_end = self.rec.result.fitness
        end = (instant.label == END or instant.time >= t_end - 1e-9) if end is None else end
        window = min(HIGHLIGHT_WINDOW, self.rec.duration / 2)
        highlight = bool(self.stop_geom_ids) and instant.time >= t_end - window - 1e-9
        m = self.model
        m.geom_rgba[:] = self.base_rgba
        self.set_state(instant.qpos)
        if highlight:
            m.geom_rgba[self.stop_geom_ids] = STOP_RGBA
        overlays = self.overlays(instant.time, end) if text else ()
        return self.renderer.render(self.data, self.decorate(instant.time, highlight), overlays)

    def close(self) -> None:
        self.renderer.close()


class SnapshotFile(TypedDict):
    """A snapshot of ``render.json``: its file, the time it shows and what happens then."""

    file: str
    time: float
    what: str


class RenderSummary(OutcomeJson):
    """``render.json``: the episode rendered, how it ended, the files written and the seconds each part took."""

    situation: SituationMeta
    stop_event: Optional[str]
    highlighted_bodies: List[str]
    fps: float
    duration: float
    frames: int
    expected_frames: int
    video: Optional[str]
    snapshots: List[SnapshotFile]
    size: List[int]
    backend: str
    seconds: Dict[str, float]           # setup, snapshots, video (and simulation, by cli/render.py)


def snapshot_name(instant: Instant, taken: Container[str]) -> str:
    name = f'snapshot_{instant.time:.3f}.png'
    if name in taken:
        name = f'snapshot_{instant.time:.3f}_{instant.label.replace(" ", "_")}.png'
    return name


def render_recording(rec: Recording, out_dir: str, size: Tuple[int, int] = (640, 480), video: bool = True,
                     backend: Optional[str] = None) -> RenderSummary:
    """Write the snapshots, ``episode.mp4`` (if ``video``) and ``render.json`` into ``out_dir``; return the summary."""
    import imageio.v2 as imageio
    os.makedirs(out_dir, exist_ok=True)
    t0 = time.perf_counter()
    scene = EpisodeScene(rec, *size, backend=backend)
    setup = time.perf_counter() - t0
    try:
        snaps: List[SnapshotFile] = []
        for inst in rec.snapshots:
            name = snapshot_name(inst, {s['file'] for s in snaps})
            imageio.imwrite(os.path.join(out_dir, name), scene.image(inst))
            snaps.append({'file': name, 'time': inst.time, 'what': inst.label})
        t1 = time.perf_counter()
        frames = 0
        if video:
            path = os.path.join(out_dir, 'episode.mp4')
            w = imageio.get_writer(path, fps=rec.fps, codec='libx264', quality=7, macro_block_size=2,
                                   ffmpeg_log_level='error')
            with w:     # (not ``as w``: imageio's stub types that as the writers' base class, without append_data)
                last = len(rec.frames) - 1
                for i, inst in enumerate(rec.frames):
                    w.append_data(scene.image(inst, end=(i == last and inst.time >= rec.result.fitness - 1e-9)))
                    frames += 1
        t2 = time.perf_counter()
    finally:
        scene.close()
    r = rec.result
    summary: RenderSummary = {
        'situation': rec.situation.describe(), 'hands': r.hands, 'command': list(r.command),
        'status': r.status, 'fitness': r.fitness, 'reached': {h: list(p) for h, p in r.reached.items()},
        'cells': None if r.cells is None else list(r.cells), 'events': [str(e) for e in r.events],
        'stop_event': scene.stop_text,
        'highlighted_bodies': [rec.model.body(b).name for b in sorted(scene.stop_bodies)],
        'fps': rec.fps, 'duration': rec.duration, 'frames': frames,
        'expected_frames': expected_frames(rec.duration, rec.fps) if video else 0,
        'video': 'episode.mp4' if video else None, 'snapshots': snaps, 'size': list(size),
        'backend': scene.renderer.backend,
        'seconds': {'setup': round(setup, 3), 'snapshots': round(t1 - t0 - setup, 3), 'video': round(t2 - t1, 3)},
    }
    with open(os.path.join(out_dir, 'render.json'), 'w') as f:
        json.dump(summary, f, indent=1)
        f.write('\n')
    return summary
