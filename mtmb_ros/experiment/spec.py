"""The ``experiment`` section of the configuration: what to run, on how many tasks, with which budget."""

from dataclasses import dataclass
import math

from mtmb_ros.params import from_mapping
from mtmb_ros.qd import ALGORITHMS
from mtmb_ros.qd.space import HAND_SETS

FAMILIES = ('talos', 'analytic')


@dataclass
class ExperimentConfig:
    """See config/default.yaml, section ``experiment``."""

    algorithm: str = 'mtmb'
    budget: int = 250
    situations: int = 2
    situation_seed: int = 0
    seed: int = 0
    hands: tuple = ('right', 'both')
    family: str = 'talos'
    results_root: str = 'results'
    checkpoint_every: int = 25
    curve_points: int = 100
    worker_retries: int = 2
    episode_timeout: float = 300.0

    @classmethod
    def from_dict(cls, d):
        """Build from a mapping; unknown keys and bad values raise ``ValueError``."""
        d = dict(d or {})
        if 'hands' in d:
            if not isinstance(d['hands'], (list, tuple)):
                raise ValueError(f'experiment: hands must be a list, got {d["hands"]!r}')
            d['hands'] = tuple(str(h) for h in d['hands'])
        for k in ('budget', 'situations', 'situation_seed', 'seed', 'checkpoint_every', 'curve_points',
                  'worker_retries'):
            if k in d and (isinstance(d[k], bool) or not isinstance(d[k], int)):
                raise ValueError(f'experiment: {k} must be an integer, got {d[k]!r}')
        return from_mapping(cls, d, 'experiment')

    def validate(self):
        if self.algorithm not in ALGORITHMS:
            raise ValueError(f'experiment: unknown algorithm {self.algorithm!r}; '
                             f'known: {", ".join(sorted(ALGORITHMS))}')
        if self.budget <= 0:
            raise ValueError(f'experiment: budget must be > 0, got {self.budget}')
        if self.situations <= 0:
            raise ValueError(f'experiment: situations must be > 0, got {self.situations}')
        if self.seed < 0 or self.situation_seed < 0:
            raise ValueError('experiment: seeds must be >= 0')
        if not self.hands or any(h not in HAND_SETS for h in self.hands) or len(set(self.hands)) != len(self.hands):
            raise ValueError(f'experiment: hands must be a non-empty subset of {list(HAND_SETS)}, '
                             f'got {list(self.hands)}')
        if self.family not in FAMILIES:
            raise ValueError(f'experiment: family must be one of {list(FAMILIES)}, got {self.family!r}')
        if self.checkpoint_every < 1 or self.curve_points < 2 or self.worker_retries < 0:
            raise ValueError('experiment: checkpoint_every >= 1, curve_points >= 2, worker_retries >= 0 required')
        if not (math.isfinite(self.episode_timeout) and self.episode_timeout > 0):
            raise ValueError('experiment: episode_timeout must be > 0')

    @property
    def n_tasks(self):
        return self.situations * len(self.hands)
