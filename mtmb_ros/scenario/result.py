"""The outcome of an episode: :class:`EpisodeResult` and the statuses it ends with.

An episode that ran past the self-collision events (``Evaluator.evaluate(..., all_rules=True)``) also holds
its outcome under each rule set, one :class:`RuleOutcome` per rule set; :meth:`EpisodeResult.for_rule` is
then the result that rule set's episode would have returned. The cells are made by the experiment's
behaviour space (``mtmb_ros/qd/behavior.py``), which the configuration hands to the episode as a
:class:`CellMap`.

The statuses are defined in :mod:`mtmb_ros.statuses` (below the simulator, which names them too) and
re-exported here.
"""

from dataclasses import dataclass, field, replace
from typing import Any, Dict, List, Mapping, NotRequired, Optional, Protocol, Sequence, Tuple, TypedDict

import numpy as np

from mtmb_ros.statuses import (CONTROLLER_FAILURE, EPISODE_STATUSES, FALL, FORBIDDEN_WALL_CONTACT,  # noqa: F401
                               INVALID_COMMAND, SELF_COLLISION, STATUSES, TIMEOUT, WORKER_TIMEOUT)

#: A wall point per hand: hand -> (X, Z) of its first wall contact.
Points = Dict[str, Tuple[float, ...]]


class CellMap(Protocol):
    """What makes a behaviour cell of reached points (``mtmb_ros.qd.behavior.BehaviorSpace``)."""

    def cells(self, reached: Mapping[str, Sequence[float]], hands: Sequence[str]) -> Optional[Tuple[int, ...]]:
        """Return the cell of the points ``reached`` by ``hands``, or None if one of them is missing."""


@dataclass(frozen=True)
class RuleOutcome:
    """The outcome of an episode under one rule set: fitness, status, reached points, cells, the stop's text."""

    fitness: float
    status: str
    reached: Points
    cells: Optional[Tuple[int, ...]]
    event: str


class RuleOutcomeJson(TypedDict):
    """A :class:`RuleOutcome` as JSON."""

    fitness: float
    status: str
    reached: Dict[str, List[float]]
    cells: Optional[List[int]]
    event: str


class OutcomeJson(TypedDict):
    """How an episode of a task ended, as JSON: its command, fitness, status, reached points, cells, events."""

    hands: str
    command: List[float]
    fitness: float
    status: str
    reached: Dict[str, List[float]]
    cells: Optional[List[int]]
    events: List[str]


class EpisodeJson(OutcomeJson):
    """An :class:`EpisodeResult` as JSON (:meth:`EpisodeResult.to_dict`)."""

    situation_id: int
    wall_time: float
    outcomes: NotRequired[Dict[str, RuleOutcomeJson]]


@dataclass
class EpisodeResult:
    """What one evaluation returns."""

    situation_id: int
    hands: str
    command: Tuple[float, ...]
    fitness: float
    status: str
    # hand -> (X, Z) wall coordinates of the first contact
    reached: Points = field(default_factory=dict)
    cells: Optional[Tuple[int, ...]] = None         # (i, j) per hand of the task, or None (no behaviour)
    events: List[str] = field(default_factory=list)
    wall_time: float = 0.0
    # rule set -> its outcome; all_rules only
    outcomes: Optional[Dict[str, RuleOutcome]] = None
    episode: int = 0            # the worker's episode id (0 in-process)

    def for_rule(self, rule: str) -> 'EpisodeResult':
        """Return the result of the episode under rule set ``rule`` (an all-rules result's outcome)."""
        if self.outcomes is None or rule not in self.outcomes:
            raise KeyError(f'this result holds no outcome of rule set {rule!r}')
        o = self.outcomes[rule]
        return replace(self, fitness=o.fitness, status=o.status, reached=dict(o.reached), cells=o.cells,
                       events=[o.event], outcomes=None)

    def to_dict(self) -> EpisodeJson:
        """Return the result as a plain (JSON-able) dict."""
        d: EpisodeJson = {
            'situation_id': self.situation_id, 'hands': self.hands, 'command': list(self.command),
            'fitness': self.fitness, 'status': self.status,
            'reached': {h: list(p) for h, p in self.reached.items()},
            'cells': None if self.cells is None else list(self.cells), 'events': list(self.events),
            'wall_time': self.wall_time}
        if self.outcomes is not None:
            d['outcomes'] = {rule: {'fitness': o.fitness, 'status': o.status,
                                    'reached': {h: list(p) for h, p in o.reached.items()},
                                    'cells': None if o.cells is None else list(o.cells), 'event': o.event}
                             for rule, o in self.outcomes.items()}
        return d


def invalid_result(situation_id: int, hands: Any, command: Any, why: Optional[str]) -> EpisodeResult:
    """Return the :class:`EpisodeResult` of a command that is not simulated (``why``: the reason, if any)."""
    try:
        raw = tuple(float(x) for x in np.asarray(command, dtype=float).ravel())
    except (TypeError, ValueError):
        raw = ()
    return EpisodeResult(situation_id, str(hands), raw, 0.0, INVALID_COMMAND, events=[why] if why else [])
