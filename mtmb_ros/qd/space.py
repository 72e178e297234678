"""The task set and the command space the algorithms search.

Every algorithm works on *genomes* in the normalised cube [0, 1]^4 (X, Z of the right hand, then X, Z of the
left hand). A task is a situation used with the right hand only or with both hands; a right-hand task reads
only the first two genes, so an elite found on a right-hand task can still be crossed with a both-hands elite
(its last two genes ride along unused). :meth:`CommandSpace.command` maps a genome to the command of a task in
wall units (m).
"""

from dataclasses import dataclass
from typing import Iterable, List, Sequence, Tuple

import numpy as np
from numpy.typing import ArrayLike

HAND_SETS = ('right', 'both')
GENES = 4


@dataclass(frozen=True)
class Task:
    """Task ``index`` of the experiment: situation ``situation`` used with ``hands``."""

    index: int
    situation: int
    hands: str

    @property
    def dims(self) -> int:
        """Return the number of genes this task reads (2 for the right hand, 4 for both)."""
        return 2 if self.hands == 'right' else 4


def make_tasks(situations: int, hands: Iterable[str] = HAND_SETS) -> List[Task]:
    """Tasks of situations ``0..situations-1``, situation-major: task 2 s is (s, right), 2 s + 1 is (s, both)."""
    hands = tuple(hands)
    if not hands or any(h not in HAND_SETS for h in hands) or len(set(hands)) != len(hands):
        raise ValueError(f'hands must be a non-empty subset of {list(HAND_SETS)}, got {list(hands)}')
    if int(situations) < 1:
        raise ValueError(f'at least one situation is needed, got {situations}')
    return [Task(i * len(hands) + j, i, h) for i in range(int(situations)) for j, h in enumerate(hands)]


class CommandSpace:
    """Bounds of the wall coordinates of a command: X in ``x_range``, Z in ``z_range`` (m), per hand."""

    def __init__(self, x_range: Sequence[float], z_range: Sequence[float]) -> None:
        self.low = np.array([x_range[0], z_range[0]] * 2, dtype=float)
        self.high = np.array([x_range[1], z_range[1]] * 2, dtype=float)
        if not (np.isfinite(self.low).all() and np.isfinite(self.high).all() and (self.high > self.low).all()):
            raise ValueError(f'command ranges must be finite with low < high, got X {x_range}, Z {z_range}')

    def command(self, genome: ArrayLike, task: Task) -> Tuple[float, ...]:
        """Command (tuple of floats, 2 or 4 values) of ``genome`` on ``task``."""
        g = np.clip(np.asarray(genome, dtype=float)[:task.dims], 0.0, 1.0)
        c = self.low[:task.dims] + g * (self.high[:task.dims] - self.low[:task.dims])
        return tuple(float(v) for v in c)

    def genome(self, command: ArrayLike) -> np.ndarray:
        """Normalised genome of a command (inverse of :meth:`command` on the genes it sets)."""
        c = np.asarray(command, dtype=float)
        return (c - self.low[:c.size]) / (self.high[:c.size] - self.low[:c.size])
