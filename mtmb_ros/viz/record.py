"""Recording an episode for rendering: MuJoCo positions at a frame rate, the snapshots, what to highlight.

:func:`record_episode` runs the episode with the evaluator everything else uses
(:meth:`Evaluator.evaluate` with its ``on_step`` observer) and keeps, besides the :class:`EpisodeResult`:
the MuJoCo ``qpos`` every ``1 / fps`` s of simulated time from the fault, and at three instants (the fault,
the first wall contact of a gripper, the end). Nothing is drawn here and nothing is kept when no one records:
rendering is always a separate pass over a finished recording, never part of an experiment's control loop.

Stop events name the bodies (or geoms) that triggered them, e.g. ``'self_collision at 4.348 s:
leg_left_3_link-leg_right_3_link'``; :func:`stop_names` takes every word of the stop event that names a body
or a geom of the model, so that any format that mentions the names is understood, and an event without names
highlights nothing (its text is still written on the frames).
"""

import copy
from dataclasses import dataclass, field
import math
import re
from typing import Any, Dict, List, Optional, Sequence, Set, Tuple, TYPE_CHECKING

import numpy as np

from mtmb_ros.qd.behavior import BehaviorSpace
from mtmb_ros.scenario.result import EpisodeResult, TIMEOUT

if TYPE_CHECKING:
    from mtmb_ros.scenario.episode import Evaluator
    from mtmb_ros.scenario.lockstep import SimulationSide
    from mtmb_ros.scenario.situation import Situation

FAULT, CONTACT, END = 'fault', 'first wall contact', 'end'
_WORD = re.compile(r'[A-Za-z_][A-Za-z0-9_]*')


@dataclass
class Instant:
    """The robot at one instant: simulated time (s) and MuJoCo positions."""

    time: float
    qpos: np.ndarray
    label: str = ''


@dataclass
class Recording:
    """An episode as rendering needs it (see :func:`record_episode`)."""

    result: EpisodeResult
    situation: 'Situation'                  # its wall gives the scene
    model: Any                              # a copy of the episode's MuJoCo model (damaged robot, its wall)
    mocap_pos: np.ndarray
    mocap_quat: np.ndarray
    fps: float
    frames: List[Instant] = field(default_factory=list)      # every 1/fps s of simulated time from the fault
    snapshots: List[Instant] = field(default_factory=list)   # at the fault, first wall contact, end
    targets: Dict[str, np.ndarray] = field(default_factory=dict)   # hand -> world point the controller aimed at
    reached: Dict[str, np.ndarray] = field(default_factory=dict)   # hand -> wall-face point of its first contact
    touch_times: Dict[str, float] = field(default_factory=dict)    # hand -> time of its first wall contact (s)
    behavior: BehaviorSpace = field(default_factory=BehaviorSpace)   # the cells drawn behind the hands

    @property
    def duration(self) -> float:
        """Return the simulated time from the fault to the end of the episode (s)."""
        return self.result.fitness - self.situation.fault_time


def expected_frames(duration: float, fps: float) -> int:
    """Return the number of frames of an episode of ``duration`` s at ``fps``: one every 1/fps s from the fault."""
    return int(math.floor(duration * fps + 1e-6)) + 1


class EpisodeRecorder:
    """The ``on_step`` observer of :meth:`Evaluator.evaluate`: keeps positions at the frame times."""

    def __init__(self, fps: float, dt: float) -> None:
        if not fps > 0:
            raise ValueError(f'fps must be > 0, got {fps}')
        self.fps, self.dt = float(fps), float(dt)
        self.frames: List[Instant] = []
        self.snapshots: List[Instant] = []
        self._next = 0          # index of the next frame
        self._touched = 0
        self.touch_times: Dict[str, float] = {}   # hand -> time of its first wall contact
        self.side: Optional['SimulationSide'] = None

    def __call__(self, side: 'SimulationSide') -> None:
        self.side = side
        d = side.sim.data
        t_rel = side.k * self.dt
        if side.k == 0:
            self.snapshots.append(Instant(float(d.time), d.qpos.copy(), FAULT))
        if t_rel + 1e-9 >= self._next / self.fps:
            self.frames.append(Instant(float(d.time), d.qpos.copy()))
            self._next += 1
        if len(side.reached) > self._touched:
            if self._touched == 0:
                self.snapshots.append(Instant(float(d.time), d.qpos.copy(), CONTACT))
            for h in side.reached:
                self.touch_times.setdefault(h, float(d.time))
            self._touched = len(side.reached)


def record_episode(evaluator: 'Evaluator', situation: 'Situation', hands: str, command: Sequence[float],
                   fps: float = 25.0, max_time: Optional[float] = None) -> Recording:
    """Run one episode with ``evaluator`` and return its :class:`Recording` (raises on an invalid command)."""
    rec = EpisodeRecorder(fps, evaluator.cfg.sim.control_dt)
    result = evaluator.evaluate(situation, hands, command, max_time=max_time, on_step=rec)
    if rec.side is None:
        raise ValueError(f'nothing was simulated: {result.status}: {"; ".join(result.events)}')
    sim, d = rec.side.sim, rec.side.sim.data
    end = Instant(float(d.time), d.qpos.copy(), END)
    sc = evaluator.cfg.scenario
    wall = situation.wall
    targets = {h: wall.to_world(result.command[2 * i], result.command[2 * i + 1], sc.target_offset)
               for i, h in enumerate(('right', 'left')[:len(result.command) // 2])}
    reached = {h: wall.to_world(x, z, wall.size[1] / 2) for h, (x, z) in result.reached.items()}
    return Recording(result, situation, copy.deepcopy(sim.model), d.mocap_pos.copy(), d.mocap_quat.copy(),
                     float(fps), rec.frames, rec.snapshots + [end], targets, reached, rec.touch_times,
                     BehaviorSpace.of(sc))


def stop_event(result: EpisodeResult) -> Optional[str]:
    """Return the event text of the stop (None for a timeout or when there is none)."""
    if result.status == TIMEOUT:
        return None
    for e in result.events:
        text = e if isinstance(e, str) else str(e)
        if text.startswith(result.status):
            return text
    others = [str(e) for e in result.events if 'hand on the wall' not in str(e)]
    return others[0] if others else None


def stop_names(result: EpisodeResult, model: Any) -> Tuple[List[int], List[int]]:
    """Bodies and geoms of ``model`` named by the stop event: (body ids, geom ids), both sorted."""
    text = stop_event(result)
    if not text:
        return [], []
    bodies: Set[int] = set()
    geoms: Set[int] = set()
    for word in _WORD.findall(text):
        for kind, out in (('body', bodies), ('geom', geoms)):
            try:
                out.add(getattr(model, kind)(word).id)
            except KeyError:
                pass
    bodies.discard(0)       # the world body (the floor's)
    for scenery in ('floor', 'wall'):   # the scene is drawn as it is: only robot parts are highlighted
        try:
            g = model.geom(scenery)
        except KeyError:
            continue
        geoms.discard(g.id)
        bodies.discard(int(model.geom_bodyid[g.id]))
    return sorted(bodies), sorted(geoms)
