"""Situations: a pre-fault posture (random hand targets), a wall and a right-leg fault.

:func:`draw_situation` draws the parameters. A prepared situation also holds the simulator and controller state
at the fault time (its *snapshot*, set by ``Evaluator.prepare``), so that every evaluation of the situation
restarts at the fault instead of re-simulating 4 of its 10 s. Sampling (drawing, preparing, drawing again when a
draw is rejected before the fault) is :mod:`mtmb_ros.experiment.situations`.
"""

from dataclasses import dataclass, field
import math
from typing import Any, Dict, final, List, Mapping, Optional, Tuple, TypedDict

import numpy as np

from mtmb_ros.control.state import ControllerState
from mtmb_ros.params import from_mapping
from mtmb_ros.robot.faults import FaultSet, sample_faults
from mtmb_ros.sim.scene import Wall


@dataclass
class ScenarioConfig:
    """Situation and episode parameters (D-Reflex's ranges; see config/default.yaml)."""

    fault_time: float = 4.0
    max_time: float = 10.0                      # f_max
    posture_time: float = 4.0                   # hands reach their pre-fault targets (min-jerk) in this time
    # The right hand's pre-fault target offset range; the left hand uses the mirror image in y.
    hand_offset_low: Tuple[float, float, float] = (-0.1, -0.4, -0.5)
    hand_offset_high: Tuple[float, float, float] = (0.2, 0.4, 0.4)
    wall_distance: Tuple[float, float] = (0.4, 1.0)
    wall_angle: Tuple[float, float] = (-1.0, 1.0)
    wall_size: Tuple[float, float, float] = (5.0, 0.05, 2.0)
    wall_center_z: float = 1.1
    command_x: Tuple[float, float] = (-0.75, 0.75)
    command_z: Tuple[float, float] = (0.25, 1.75)
    target_offset: float = 0.07                 # hand target in front of the wall's mid-plane (m)
    reach_time: float = 0.0                     # 0: the contact target is a step (D-Reflex); > 0: min-jerk
    cell_size: float = 0.2
    p_damage: float = 0.5
    p_amputated: float = 0.25
    p_passive: float = 0.375
    p_locked: float = 0.375
    max_draws: int = 100                        # rejected draws allowed per situation
    stop_rules: str = 'none'                    # what counts as a self-collision (scenario/stop_rules.py)
    start_posture: str = 'inria_start'          # half_sitting (SRDF) or inria_start (D-Reflex)

    @classmethod
    def from_dict(cls, d: Optional[Mapping[str, Any]]) -> 'ScenarioConfig':
        """Build from a mapping (a config section); unknown keys and bad values raise ``ValueError``."""
        cfg: ScenarioConfig = from_mapping(cls, d, 'scenario')
        return cfg

    def validate(self) -> None:
        if not 0 < self.fault_time < self.max_time:
            raise ValueError('scenario: 0 < fault_time < max_time is required')
        if not 0 <= self.posture_time <= self.fault_time:
            raise ValueError('scenario: posture_time must be within [0, fault_time]')
        for k in ('wall_distance', 'wall_angle', 'command_x', 'command_z'):
            lo, hi = getattr(self, k)
            if not (math.isfinite(lo) and math.isfinite(hi) and lo <= hi):
                raise ValueError(f'scenario: {k} must be a finite range [low, high]')
        if any(lo > hi for lo, hi in zip(self.hand_offset_low, self.hand_offset_high)):
            raise ValueError('scenario: hand_offset_low must be <= hand_offset_high')
        if self.cell_size <= 0 or self.reach_time < 0 or self.max_draws < 1:
            raise ValueError('scenario: cell_size > 0, reach_time >= 0 and max_draws >= 1 are required')
        Wall(self.wall_distance[0], 0.0, self.wall_size, self.wall_center_z)   # raises if impossible
        from mtmb_ros.scenario.stop_rules import check_rule_set
        check_rule_set(self.stop_rules)
        if self.start_posture not in ('half_sitting', 'inria_start'):
            raise ValueError(f"scenario.start_posture must be 'half_sitting' or 'inria_start', got "
                             f'{self.start_posture!r}')

    def command_bounds(self, hands: str) -> Tuple[np.ndarray, np.ndarray]:
        """Lower and upper bounds of a command for ``hands`` ('right': X, Z; 'both': X, Z, X, Z)."""
        lo = [self.command_x[0], self.command_z[0]]
        hi = [self.command_x[1], self.command_z[1]]
        k = 1 if hands == 'right' else 2
        return np.array(lo * k), np.array(hi * k)


class WallMeta(TypedDict):
    """Where the wall stands: its distance (m) and angle (rad) to the robot."""

    distance: float
    angle: float


@final
class SituationMeta(TypedDict):
    """A situation's parameters as JSON (:meth:`Situation.describe`): what a folder and a cache key store."""

    id: int
    seed: int
    right_offset: List[float]
    left_offset: List[float]
    wall: WallMeta
    faults: List[List[str]]         # [joint, kind] pairs (robot/faults.py)
    fault_time: float


@dataclass
class Snapshot:
    """Simulator and controller state at the fault time."""

    robot: Any                   # sim.simulator.RobotState of the undamaged robot
    controller: ControllerState


@dataclass
class Situation:
    """One situation; with ``hands`` ('right' or 'both') it makes a task."""

    id: int
    seed: int
    right_offset: np.ndarray
    left_offset: np.ndarray
    wall: Wall
    faults: FaultSet
    fault_time: float = 4.0
    snapshot: Any = field(default=None, repr=False)     # its Snapshot once prepared, None before
    draws: int = 1           # how many draws it took (rejections + 1)
    # rule set -> the pre-fault event it would reject
    prefault: Optional[Dict[str, str]] = field(default=None, repr=False)

    def describe(self) -> SituationMeta:
        """Plain dict (JSON-able) of the parameters; the snapshot is recomputed from them, never stored."""
        return {
            'id': self.id, 'seed': self.seed, 'right_offset': self.right_offset.tolist(),
            'left_offset': self.left_offset.tolist(),
            'wall': {'distance': self.wall.distance, 'angle': self.wall.angle},
            'faults': [[f.joint, f.kind] for f in self.faults.faults], 'fault_time': self.fault_time,
        }


def draw_situation(rng: np.random.Generator, cfg: ScenarioConfig, sid: int = 0, seed: int = 0) -> Situation:
    """Draw situation parameters (no simulation) from ``rng``."""
    lo, hi = np.array(cfg.hand_offset_low), np.array(cfg.hand_offset_high)
    right = rng.uniform(lo, hi)
    left = rng.uniform(lo, hi) * np.array([1.0, -1.0, 1.0])
    wall = Wall(rng.uniform(*cfg.wall_distance), rng.uniform(*cfg.wall_angle), cfg.wall_size, cfg.wall_center_z)
    faults = sample_faults(rng, cfg.p_damage, cfg.p_amputated, cfg.p_passive, cfg.p_locked)
    return Situation(sid, seed, right, left, wall, faults, cfg.fault_time)


def situation_from_dict(d: SituationMeta, cfg: Optional[ScenarioConfig] = None) -> Situation:
    """Rebuild a :class:`Situation` from :meth:`Situation.describe` (without its snapshot); validates."""
    cfg = cfg or ScenarioConfig()
    try:
        right = np.asarray(d['right_offset'], dtype=float)
        left = np.asarray(d['left_offset'], dtype=float)
        wall = Wall(float(d['wall']['distance']), float(d['wall']['angle']), cfg.wall_size, cfg.wall_center_z)
        faults = FaultSet.from_pairs(d['faults'])
        fault_time = float(d.get('fault_time', cfg.fault_time))
    except (KeyError, TypeError) as e:
        raise ValueError(f'malformed situation: {e}') from None
    if right.shape != (3,) or left.shape != (3,) or not (np.isfinite(right).all() and np.isfinite(left).all()):
        raise ValueError('situation hand offsets must be 3 finite numbers each')
    if not 0 < fault_time < cfg.max_time:
        raise ValueError(f'situation fault_time {fault_time} is outside (0, {cfg.max_time})')
    return Situation(int(d.get('id', 0)), int(d.get('seed', 0)), right, left, wall, faults, fault_time)
