"""The ask/tell interface every algorithm implements.

Any evaluator (in-process, analytic, a pool of ROS workers) can drive it.

``ask()`` returns the next :class:`Ask` (a genome to evaluate on a task) or ``None`` when the algorithm has
nothing to propose now (its budget is all asked, or a task-wise run waits for the results of its task);
``tell(ask, outcome)`` inserts the result. An algorithm never counts evaluations itself beyond its budget of
asks, and its only randomness is its own ``numpy`` Generator, so the same seed and the same sequence of calls
give the same asks: this is what makes resuming from the evaluation log exact.
"""

from dataclasses import dataclass, field
from typing import Any, ClassVar, Dict, Iterable, List, NamedTuple, Optional, Sequence, Tuple, TypedDict

import numpy as np
from numpy.typing import ArrayLike

from .archive import Cell, Elite, MultiTaskArchive, Reached
from .registry import make_params
from .space import GENES, Task
from .variation import VariationConfig


class ParentJson(TypedDict):
    """A parent as a log row holds it."""

    task: int
    cell: Optional[List[int]]
    evaluation: int


class Parent(NamedTuple):
    """A parent of a variation: the task, cell and log evaluation of the elite, as they were at the ask."""

    task: int
    cell: Optional[Cell]
    evaluation: int = -1

    def to_dict(self) -> 'ParentJson':
        """Return the parent as a log row writes it."""
        return {'task': int(self.task), 'cell': None if self.cell is None else [int(c) for c in self.cell],
                'evaluation': int(self.evaluation)}


def parent_of(task: int, elite: Elite) -> Parent:
    """Return the :class:`Parent` record of ``elite`` of ``task``."""
    return Parent(int(task), elite.cell, int(elite.evaluation))


#: What :meth:`Algorithm._propose` returns: task, genome, origin, parents.
Proposal = Tuple[int, ArrayLike, str, Tuple[Parent, ...]]


@dataclass
class Ask:
    """One evaluation to run."""

    id: int                  # 0, 1, ... in the order of the asks
    task: int
    genome: np.ndarray       # normalised, GENES values
    origin: str              # 'random', 'variation' or 'grid'
    parents: Tuple[Parent, ...] = ()      # the elites crossed, for variation


@dataclass
class Outcome:
    """What an evaluation returned (an EpisodeResult reduced to what the algorithms need)."""

    fitness: float
    cell: Optional[Cell] = None                     # behaviour cell(s), None when no behaviour
    reached: Reached = field(default_factory=dict)
    status: str = ''


@dataclass
class NoParams:
    """The parameters of an algorithm that has none."""


class Algorithm:
    """Base class: the budget of asks, the archive and the generator.

    A subclass sets ``name`` (its key in the configuration), ``title`` (its name in reports) and ``Params`` (a
    dataclass of its parameters, each field made by :func:`mtmb_ros.qd.registry.param`), and is registered
    with :func:`mtmb_ros.qd.registry.register`. ``self.p`` is its ``Params``, the given values over the defaults.
    """

    name = 'base'
    title = ''
    Params: ClassVar[type] = NoParams

    def __init__(self, tasks: Iterable[Task], budget: int, seed: int, f_max: float,
                 params: Optional[Dict[str, Any]] = None,
                 variation: Optional[VariationConfig] = None) -> None:
        if int(budget) <= 0:
            raise ValueError(f'the budget must be > 0, got {budget}')
        self.tasks = list(tasks)
        self.budget = int(budget)
        self.seed = int(seed)
        self.params = dict(params or {})
        self.p: Any = make_params(type(self), self.params)
        self.variation = variation or VariationConfig()
        self.rng = np.random.default_rng(np.random.SeedSequence([self.seed, 0x6d746d62]))
        self.archive = MultiTaskArchive(len(self.tasks), f_max)
        self.asked = 0
        self.told = 0

    def ask(self) -> Optional[Ask]:
        """Next :class:`Ask`, or ``None`` (budget asked, or nothing until a tell)."""
        if self.asked >= self.budget:
            return None
        proposal = self._propose()
        if proposal is None:
            return None
        task, genome, origin, parents = proposal
        a = Ask(self.asked, int(task), np.asarray(genome, dtype=float), origin, parents)
        self.asked += 1
        return a

    def tell(self, ask: Ask, outcome: Outcome, command: Sequence[float] = (), evaluation: int = -1) -> str:
        """Insert the outcome of ``ask``; return the insertion status (see archive.py)."""
        self.told += 1
        elite = Elite(tuple(float(g) for g in ask.genome), tuple(command), float(outcome.fitness),
                      None if outcome.cell is None else tuple(outcome.cell), dict(outcome.reached), evaluation)
        status = self.archive.insert(ask.task, elite)
        self._told(ask, outcome, status)
        return status

    # -- for subclasses ---------------------------------------------------------------------------------
    def _propose(self) -> Optional[Proposal]:
        """Return ``(task, genome, origin, parents)`` or None."""
        raise NotImplementedError

    def _told(self, ask: Ask, outcome: Outcome, status: str) -> None:
        """Run after an insertion (a hook for subclasses)."""

    def _random_genome(self) -> np.ndarray:
        """Return a uniform genome in [0, 1]^GENES."""
        return self.rng.random(GENES)
