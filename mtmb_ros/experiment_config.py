"""The ``experiment`` section of the configuration: what to run, on how many tasks, with which budget.

It lives beside :mod:`mtmb_ros.config`, which reads it, not in :mod:`mtmb_ros.experiment`, which reads the
whole configuration (the section would import upwards from there).
"""

from dataclasses import dataclass
import math
from typing import Any, Mapping, Optional, Tuple

from mtmb_ros.params import from_mapping
from mtmb_ros.qd import ALGORITHMS
from mtmb_ros.qd.space import HAND_SETS

FAMILIES = ('talos', 'analytic')
#: Upper bounds (documented in config/default.yaml): the paper's protocol is 100 situations and 25,000
#: evaluations; these leave two orders of magnitude above it and keep a request from asking for years of work
#: before the first evaluation (each Talos situation is seconds of physics to prepare).
MAX_SITUATIONS = 10_000
MAX_BUDGET = 1_000_000


@dataclass
class ExperimentConfig:
    """See config/default.yaml, section ``experiment``."""

    algorithm: str = 'mtmb'
    budget: int = 250
    situations: int = 2
    situation_seed: int = 0
    seed: int = 0
    hands: Tuple[str, ...] = ('right', 'both')
    family: str = 'talos'
    results_root: str = 'results'
    checkpoint_every: int = 25
    curve_points: int = 100
    worker_retries: int = 2
    episode_timeout: float = 300.0
    reuse_episodes: bool = False

    @classmethod
    def from_dict(cls, d: Optional[Mapping[str, Any]]) -> 'ExperimentConfig':
        """Build from a mapping; unknown keys and bad values raise ``ValueError`` naming the key."""
        cfg: ExperimentConfig = from_mapping(cls, d, 'experiment')
        return cfg

    def validate(self) -> None:
        if self.algorithm not in ALGORITHMS:
            raise ValueError(f'experiment.algorithm: unknown algorithm {self.algorithm!r}; '
                             f'known: {", ".join(sorted(ALGORITHMS))}')
        if not 0 < self.budget <= MAX_BUDGET:
            raise ValueError(f'experiment.budget: expected an integer in [1, {MAX_BUDGET}], got {self.budget}')
        if not 0 < self.situations <= MAX_SITUATIONS:
            raise ValueError(f'experiment.situations: expected an integer in [1, {MAX_SITUATIONS}], '
                             f'got {self.situations}')
        for k in ('seed', 'situation_seed'):
            if not 0 <= getattr(self, k) < 2 ** 63:
                raise ValueError(f'experiment.{k}: expected an integer in [0, 2^63), got {getattr(self, k)}')
        if not self.hands or any(h not in HAND_SETS for h in self.hands) or len(set(self.hands)) != len(self.hands):
            raise ValueError(f'experiment.hands: expected a non-empty subset of {list(HAND_SETS)}, '
                             f'got {list(self.hands)}')
        if self.family not in FAMILIES:
            raise ValueError(f'experiment.family: expected one of {list(FAMILIES)}, got {self.family!r}')
        if not self.results_root.strip() or '\0' in self.results_root:
            raise ValueError(f'experiment.results_root: expected a folder name, got {self.results_root!r}')
        for k, low, high in (('checkpoint_every', 1, 10 ** 9), ('curve_points', 2, 10 ** 6),
                             ('worker_retries', 0, 1000)):
            if not low <= getattr(self, k) <= high:
                raise ValueError(f'experiment.{k}: expected an integer in [{low}, {high}], got {getattr(self, k)}')
        if not (math.isfinite(self.episode_timeout) and 0 < self.episode_timeout <= 86400):
            raise ValueError(f'experiment.episode_timeout: expected seconds in (0, 86400], '
                             f'got {self.episode_timeout}')

    @property
    def n_tasks(self) -> int:
        return self.situations * len(self.hands)
