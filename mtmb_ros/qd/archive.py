"""Per-task archives that grow as behaviours are discovered (cell -> elite), as in the paper.

A behaviour cell is the tuple of 20 cm wall squares holding the *reached* contact position(s): 2 integers for a
right-hand task, 4 for both hands. The map starts empty and a cell exists once something reached it. An
evaluation whose hand(s) never touched the wall has no behaviour and never enters an archive.
Insertion rule: a new cell is added; an occupied cell is replaced only by a strictly greater fitness.
"""

from dataclasses import dataclass, field
from typing import Dict, List, Optional, Tuple, TypedDict

import numpy as np

#: A behaviour cell: 2 integers (right hand) or 4 (both hands).
Cell = Tuple[int, ...]
#: A point reached on the wall per hand: hand -> (X, Z).
Reached = Dict[str, Tuple[float, ...]]

NEW, IMPROVED, REJECTED, NO_BEHAVIOUR = 'new', 'improved', 'rejected', 'no_behaviour'


class EliteJson(TypedDict):
    """An elite as ``archives.json`` holds it."""

    genome: List[float]
    command: List[float]
    fitness: float
    cell: Optional[List[int]]
    reached: Dict[str, List[float]]
    evaluation: int


@dataclass
class Elite:
    """An evaluated command kept in an archive."""

    genome: Tuple[float, ...]    # normalised genes (see space.py)
    command: Tuple[float, ...]   # the evaluated command in wall units
    fitness: float
    cell: Optional[Cell]         # None: no behaviour (such an elite is never kept)
    reached: Reached = field(default_factory=dict)    # hand -> (X, Z) reached on the wall
    evaluation: int = -1     # index of the evaluation in the experiment's log (1-based), -1 if unknown

    def to_dict(self) -> 'EliteJson':
        """Return the elite as JSON-ready data."""
        return {'genome': list(self.genome), 'command': list(self.command), 'fitness': self.fitness,
                'cell': None if self.cell is None else list(self.cell),
                'reached': {h: list(p) for h, p in self.reached.items()}, 'evaluation': self.evaluation}

    @classmethod
    def from_dict(cls, d: 'EliteJson') -> 'Elite':
        """Build from :meth:`to_dict`'s data."""
        cell = d['cell']
        return cls(tuple(d['genome']), tuple(d['command']), float(d['fitness']), None if cell is None else tuple(cell),
                   {h: tuple(p) for h, p in d.get('reached', {}).items()}, int(d.get('evaluation', -1)))


class Archive:
    """The archive of one task: an insertion-ordered map cell -> :class:`Elite`."""

    def __init__(self, f_max: float, tol: float = 1e-9) -> None:
        self.f_max = float(f_max)
        self.tol = tol
        self.elites: Dict[Cell, Elite] = {}

    def __len__(self) -> int:
        return len(self.elites)

    def insert(self, elite: Elite) -> str:
        """Insert ``elite``; return NEW, IMPROVED, REJECTED or NO_BEHAVIOUR (cell is None)."""
        if elite.cell is None:
            return NO_BEHAVIOUR
        cell = tuple(int(c) for c in elite.cell)
        old = self.elites.get(cell)
        if old is None:
            self.elites[cell] = elite
            return NEW
        if elite.fitness > old.fitness:
            self.elites[cell] = elite
            return IMPROVED
        return REJECTED

    def is_solution(self, elite: Elite) -> bool:
        """Whether ``elite`` reaches f_max (the timeout): a solution."""
        return elite.fitness >= self.f_max - self.tol

    def solutions(self) -> List[Elite]:
        """Return the elites that are solutions, in insertion order."""
        return [e for e in self.elites.values() if self.is_solution(e)]

    def random_elite(self, rng: np.random.Generator) -> Elite:
        """Draw an elite uniformly (``rng``: numpy Generator); the order is the insertion order."""
        values = list(self.elites.values())
        return values[int(rng.integers(len(values)))]

    def qd_score(self) -> float:
        """Sum of the fitness of the elites (the QD-score of this task)."""
        return float(sum(e.fitness for e in self.elites.values()))

    def to_list(self) -> List['EliteJson']:
        """Return the elites as JSON-ready data, in insertion order."""
        return [e.to_dict() for e in self.elites.values()]


class MultiTaskArchive:
    """One :class:`Archive` per task."""

    def __init__(self, n_tasks: int, f_max: float) -> None:
        self.archives = [Archive(f_max) for _ in range(int(n_tasks))]
        self.f_max = float(f_max)

    def __getitem__(self, task: int) -> Archive:
        return self.archives[task]

    def __len__(self) -> int:
        return len(self.archives)

    def insert(self, task: int, elite: Elite) -> str:
        """Insert ``elite`` in the archive of ``task``; return the insertion status."""
        return self.archives[task].insert(elite)

    def n_elites(self) -> int:
        """Return the number of elites over all tasks."""
        return sum(len(a) for a in self.archives)

    def nonempty(self) -> List[int]:
        """Return the indices of the tasks that hold at least one elite."""
        return [i for i, a in enumerate(self.archives) if len(a)]

    def solutions_per_task(self) -> np.ndarray:
        """Return the number of solutions of each task."""
        return np.array([len(a.solutions()) for a in self.archives], dtype=int)
