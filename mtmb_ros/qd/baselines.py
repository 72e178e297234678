"""The paper's three baselines, at the same budget as MTMB-MAP-Elites.

- :class:`RandomSearch`: a uniform command on a task drawn uniformly, for every evaluation.
- :class:`GridSearch`: the same regular grid of commands on every task. The paper writes "a 5x5 grid for the
  right hand and a 5x2 grid for both hands" to give B/n = 125 evaluations per task, but those grids hold 25 and
  (5x2)^2 = 100 commands. ``mode: balanced`` (the default) uses, per task, the regular grid with the most
  points not above B/n whose per-dimension counts differ by at most one (B/n = 125: 11 x 11 = 121 for the right
  hand, 3 x 3 x 3 x 4 = 108 for both); ``mode: paper`` uses the literal 5 x 5 and (5 x 2) x (5 x 2) grids
  (fewer evaluations than the budget: the run ends when the grids are done). ``counts`` sets the grids
  explicitly.
- :class:`TaskWiseMapElites`: plain MAP-Elites on each task alone with B/n evaluations: random commands until
  its archive holds ``init_elites`` elites (default 1), then variation of two uniform elites of its own archive.

Grid and task-wise searches are sequential per task; as in the paper, the tasks are taken in a random order.
"""

from dataclasses import dataclass
import itertools
from typing import Any, Dict, List, Optional, Sequence, Tuple

import numpy as np

from .base import Algorithm, parent_of, Proposal
from .registry import int_at_least, param, register
from .variation import vary


@register
class RandomSearch(Algorithm):
    """Uniform random commands on uniform random tasks."""

    name, title = 'random', 'Random search'

    def _propose(self) -> Optional[Proposal]:
        return int(self.rng.integers(len(self.tasks))), self._random_genome(), 'random', ()


def balanced_counts(points: int, dims: int) -> Tuple[int, ...]:
    """Per-dimension counts (differing by at most one) of the largest regular grid with <= ``points`` points."""
    if points < 1:
        raise ValueError(f'a grid needs at least one point per task, got {points}')
    k = max(1, int(np.floor(points ** (1.0 / dims) + 1e-9)))
    while (k + 1) ** dims <= points:
        k += 1
    counts = [k] * dims
    for i in range(dims):          # raise dimensions one by one while the grid still fits
        trial = counts.copy()
        trial[dims - 1 - i] += 1
        if int(np.prod(trial)) <= points:
            counts = trial
    return tuple(counts)


def grid_points(counts: Sequence[int]) -> np.ndarray:
    """Normalised grid: cell centres of ``counts[i]`` equal intervals per dimension (0.5 for a count of 1)."""
    axes = [(np.arange(c) + 0.5) / c for c in counts]
    return np.array(list(itertools.product(*axes)), dtype=float)


PAPER_COUNTS: Dict[str, Tuple[int, ...]] = {'right': (5, 5), 'both': (5, 2, 5, 2)}


def _grid_counts(v: Any) -> bool:
    if not isinstance(v, dict) or set(v) - {'right', 'both'}:
        return False
    return all(isinstance(c, list) and len(c) == {'right': 2, 'both': 4}[h]
               and all(isinstance(x, int) and not isinstance(x, bool) and 1 <= x <= 1000 for x in c)
               for h, c in v.items())


@register
class GridSearch(Algorithm):
    """The same grid of commands on every task, tasks in a random order."""

    name, title = 'grid', 'Grid search'

    @dataclass
    class Params:
        """``algorithms.grid``."""

        mode: str = param('balanced', lambda v: v in ('balanced', 'paper'), "'balanced' or 'paper'")
        counts: Dict[str, List[int]] = param({}, _grid_counts,
                                             'a mapping {right: [2 integers >= 1], both: [4 integers >= 1]}')

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        mode = self.p.mode
        per_task = self.budget // len(self.tasks)
        counts = self.p.counts or {}
        self.counts: Dict[str, Tuple[int, ...]] = {}
        for hands, dims in (('right', 2), ('both', 4)):
            if hands in counts:
                c = tuple(int(v) for v in counts[hands])
                if len(c) != dims or min(c) < 1:
                    raise ValueError(f'grid: counts.{hands} needs {dims} positive integers, got {list(c)}')
            elif mode == 'paper':
                c = PAPER_COUNTS[hands]
            elif mode == 'balanced':
                c = balanced_counts(per_task, dims)
            else:
                raise ValueError(f"grid: mode must be 'balanced' or 'paper', got {mode!r}")
            self.counts[hands] = c
        self.points = {h: grid_points(c) for h, c in self.counts.items()}
        order = self.rng.permutation(len(self.tasks))
        self.queue = [(int(t), p) for t in order for p in range(len(self.points[self.tasks[t].hands]))]
        self.queue.reverse()    # pop() from the end
        self.budget = min(self.budget, len(self.queue))

    def _propose(self) -> Optional[Proposal]:
        t, p = self.queue.pop()
        g = np.zeros(4)
        pt = self.points[self.tasks[t].hands][p]
        g[:pt.size] = pt
        if pt.size == 2:
            g[2:] = 0.5
        return t, g, 'grid', ()


@register
class TaskWiseMapElites(Algorithm):
    """MAP-Elites on each task alone, B/n evaluations per task, tasks in a random order."""

    name, title = 'taskwise', 'Task-wise MAP-Elites'

    @dataclass
    class Params:
        """``algorithms.taskwise``."""

        init_elites: int = param(1, int_at_least(1), 'an integer >= 1')

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self.init_elites = int(self.p.init_elites)
        if self.init_elites < 1:
            raise ValueError(f'taskwise: init_elites must be >= 1, got {self.init_elites}')
        n = len(self.tasks)
        self.per_task = self.budget // n
        if self.per_task < 1:
            raise ValueError(f'taskwise: a budget of {self.budget} gives no evaluation to each of {n} tasks')
        self.budget = self.per_task * n
        self.order = [int(t) for t in self.rng.permutation(n)]
        self.current = 0           # position in order
        self.asked_on = 0          # asks made on the current task

    def _propose(self) -> Optional[Proposal]:
        if self.asked_on >= self.per_task:
            self.current += 1
            self.asked_on = 0
        t = self.order[self.current]
        self.asked_on += 1
        arch = self.archive[t]
        if len(arch) < self.init_elites:
            return t, self._random_genome(), 'random', ()
        ei, ej = arch.random_elite(self.rng), arch.random_elite(self.rng)
        child = vary(ei.genome, ej.genome, self.variation, self.rng)
        return t, child, 'variation', (parent_of(t, ei), parent_of(t, ej))
