"""A cheap analytic task family with the structure of the Talos problem (evaluations take microseconds).

It exists to test and compare the algorithms with many replications in seconds; it never stands in for Talos
in the demo or in results. Task ``(situation s, hands)`` of a family drawn from ``seed``:

- *Reach*: a hand commanded at wall point ``c`` (normalised, in [0, 1]^2) reaches ``c + offset_s`` (the
  damaged robot misses its target, as in the paper), and only if it is inside the situation's reachable
  rectangle; otherwise it never touches the wall: no behaviour, and a low fitness.
- *Safe zones*: every situation has one safe disc per hand; their centres are a family-wide centre plus a small
  situation-specific shift (what makes tasks share solutions), their radii are drawn per situation, and a share
  ``p_hopeless`` of the situations has none (unsolvable, like the falls no contact prevents).
- *Fitness*: f_max when every active hand reached inside its safe disc; otherwise a time before f_max that
  decreases with the distance to the disc (a fall sooner the worse the contact), and ``no_contact_time`` when
  a hand missed the wall.
- *Behaviour*: the reached point(s) are mapped to wall coordinates through the command box of the behaviour
  space (Talos' X x Z ranges by default) and binned in its cells (20 cm), as for Talos.

Both-hands tasks need both hands in their discs, so they are rarer, as in the paper.
"""

from dataclasses import dataclass
import math
from typing import Any, Dict, List, Mapping, Optional, Sequence, Tuple, TypedDict

import numpy as np
from numpy.typing import ArrayLike

from mtmb_ros.params import from_mapping
from mtmb_ros.scenario.result import EpisodeResult, FALL, TIMEOUT

from .archive import Cell, Reached
from .base import Algorithm, Ask, Outcome
from .behavior import BehaviorSpace
from .space import Task


class Disc(TypedDict):
    """One analytic situation: the disc of saving commands of each hand and what the features observe of it."""

    centre: Dict[str, np.ndarray]       # hand -> the disc's centre (unit genome coordinates)
    radius: float                       # 0: a hopeless situation
    offset: Dict[str, np.ndarray]       # hand -> where its genome lands, shifted (observable)
    margin: np.ndarray                  # genome margin outside which a hand misses the wall (observable)


@dataclass
class AnalyticConfig:
    """Parameters of the family (config section ``analytic``)."""

    f_max: float = 10.0
    fault_time: float = 4.0
    center: Tuple[float, float] = (0.62, 0.55)       # family-wide safe-zone centre (normalised X, Z)
    center_spread: float = 0.12        # situation-specific shift of the centre (std, per axis)
    left_shift: Tuple[float, float] = (-0.25, 0.0)   # the left hand's disc is beside the right one's
    radius: Tuple[float, float] = (0.1, 0.25)      # safe-disc radius range (normalised)
    p_hopeless: float = 0.3
    offset_std: float = 0.05           # reached = command + offset (per situation and hand)
    reach_margin: Tuple[float, float] = (0.05, 0.2)  # reachable rectangle: [m, 1 - m] with m drawn in this range
    no_contact_time: float = 4.5

    @classmethod
    def from_dict(cls, d: Optional[Mapping[str, Any]]) -> 'AnalyticConfig':
        """Build from a mapping; unknown keys and bad values raise ``ValueError``."""
        cfg: AnalyticConfig = from_mapping(cls, d, 'analytic')
        return cfg

    def validate(self) -> None:
        """Raise ``ValueError`` for inconsistent parameters."""
        if not 0 < self.fault_time < self.f_max:
            raise ValueError('analytic: 0 < fault_time < f_max is required')
        if not (0 <= self.radius[0] <= self.radius[1]) or not 0 <= self.p_hopeless <= 1:
            raise ValueError('analytic: 0 <= radius low <= high and p_hopeless in [0, 1] are required')


class AnalyticFamily:
    """The tasks of ``n`` situations drawn from ``seed``; :meth:`evaluate` is pure and deterministic."""

    def __init__(self, n: int, seed: int, cfg: Optional[AnalyticConfig] = None,
                 behavior: Optional[BehaviorSpace] = None) -> None:
        self.cfg = cfg or AnalyticConfig()
        self.seed = int(seed)
        self.behavior = behavior or BehaviorSpace()
        self.space = self.behavior.commands()
        self.n = int(n)
        self._situations: Dict[int, Disc] = {}

    def situation(self, i: int) -> Disc:
        """Return the parameters of situation ``i`` (drawn from its own stream: independent of ``n``)."""
        if i not in self._situations:
            self._situations[i] = self._draw(i)
        return self._situations[i]

    def _draw(self, i: int) -> Disc:
        c = self.cfg
        rng = np.random.default_rng(np.random.SeedSequence([self.seed, int(i), 0x616e61]))
        centre = np.array(c.center) + rng.normal(0.0, c.center_spread, 2)
        hopeless = rng.random() < c.p_hopeless
        radius = 0.0 if hopeless else rng.uniform(*c.radius)
        return {
            'centre': {'right': centre, 'left': centre + np.array(c.left_shift)},
            'radius': radius,
            'offset': {'right': rng.normal(0.0, c.offset_std, 2), 'left': rng.normal(0.0, c.offset_std, 2)},
            'margin': rng.uniform(*c.reach_margin, 2),
        }

    def evaluate(self, situation: int, hands: str,
                 genome: ArrayLike) -> Tuple[float, Optional[Cell], Reached, str]:
        """Return ``(fitness, cell or None, reached {hand: (X, Z) on the wall}, status)`` of a genome."""
        c, s = self.cfg, self.situation(int(situation))
        g = np.asarray(genome, dtype=float)
        active = ('right',) if hands == 'right' else ('right', 'left')
        reached: Reached = {}
        worst = 0.0
        lo, hi = s['margin'], 1.0 - s['margin']
        for k, h in enumerate(active):
            p = g[2 * k:2 * k + 2] + s['offset'][h]
            if np.any(p < lo) or np.any(p > hi):
                return c.no_contact_time, None, reached, FALL
            lo_w, hi_w = self.space.low[:2], self.space.high[:2]
            reached[h] = tuple(float(v) for v in lo_w + p * (hi_w - lo_w))
            d = float(np.linalg.norm(p - s['centre'][h])) - s['radius']
            worst = max(worst, d)
        cell = self.behavior.cells(reached, active)
        if s['radius'] > 0 and worst <= 0:
            return c.f_max, cell, reached, TIMEOUT
        t = c.fault_time + (c.f_max - c.fault_time) * math.exp(-4.0 * max(worst, 0.0)) * 0.95
        return float(t), cell, reached, FALL

    def result(self, situation: int, hands: str, command: Sequence[float], genome: ArrayLike) -> EpisodeResult:
        """Return the :class:`~mtmb_ros.scenario.result.EpisodeResult` of ``genome`` (``command`` in wall units)."""
        f, cell, reached, status = self.evaluate(situation, hands, genome)
        return EpisodeResult(int(situation), hands, tuple(float(c) for c in command), f, status, reached, cell)


def run_on_family(alg: Algorithm, family: AnalyticFamily, tasks: Sequence[Task]) -> List[Ask]:
    """Ask and tell ``alg`` on ``family`` until it has nothing to ask; return the asks in order."""
    asks: List[Ask] = []
    while True:
        a = alg.ask()
        if a is None:
            return asks
        t = tasks[a.task]
        f, cell, reached, status = family.evaluate(t.situation, t.hands, a.genome)
        alg.tell(a, Outcome(f, cell, reached, status))
        asks.append(a)
