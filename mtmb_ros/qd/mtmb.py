"""MTMB-MAP-Elites (the paper's algorithm).

1. Random commands on tasks drawn uniformly until the archives hold ``init_elites`` elites in total (the paper's
   rule of thumb: as many as there are tasks, the default when ``init_elites`` is 0).
2. Then, for every evaluation: draw two tasks uniformly among those that hold elites (independently, so they
   may be the same task), one uniform elite of each, cross them over and mutate the child (variation.py),
   evaluate it on a task drawn uniformly among all tasks, and insert it in that task's archive.

With several workers the runner asks ahead, one ask per idle worker: an ask is then made from the archives as
they are when it is asked (results still running are not in them). With one worker this is the paper's
sequential loop.
"""

from dataclasses import dataclass
from typing import Any, Optional

from .base import Algorithm, parent_of, Proposal
from .registry import int_at_least, param, register
from .variation import vary


@register
class MTMBMapElites(Algorithm):
    """Multi-Task Multi-Behavior MAP-Elites."""

    name, title = 'mtmb', 'MTMB-MAP-Elites'

    @dataclass
    class Params:
        """``algorithms.mtmb``."""

        init_elites: int = param(0, int_at_least(0), 'an integer >= 0 (0: the number of tasks)')

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        n = int(self.p.init_elites)
        if n < 0:
            raise ValueError(f'mtmb: init_elites must be >= 0, got {n}')
        self.init_elites = n or len(self.tasks)
        self.initialising = True

    def _propose(self) -> Optional[Proposal]:
        if self.initialising and self.archive.n_elites() >= self.init_elites:
            self.initialising = False
        if self.initialising:
            return int(self.rng.integers(len(self.tasks))), self._random_genome(), 'random', ()
        full = self.archive.nonempty()
        ti, tj = (full[int(self.rng.integers(len(full)))] for _ in range(2))
        ei, ej = self.archive[ti].random_elite(self.rng), self.archive[tj].random_elite(self.rng)
        child = vary(ei.genome, ej.genome, self.variation, self.rng)
        task = int(self.rng.integers(len(self.tasks)))
        return task, child, 'variation', (parent_of(ti, ei), parent_of(tj, ej))
