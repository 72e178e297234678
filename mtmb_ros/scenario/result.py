"""The outcome of an episode: :class:`EpisodeResult` and the statuses it ends with.

The statuses are defined here and nowhere else in Python; ``msg_defs/msg/EpisodeResult.msg`` carries the same
strings as its ``STATUS_*`` constants (``test/test_interfaces.py`` checks that they agree).
"""

from dataclasses import dataclass, field
from typing import Optional

import numpy as np

TIMEOUT = 'timeout'
FALL = 'fall'
SELF_COLLISION = 'self_collision'
FORBIDDEN_WALL_CONTACT = 'forbidden_wall_contact'
CONTROLLER_FAILURE = 'controller_failure'
INVALID_COMMAND = 'invalid_command'
WORKER_TIMEOUT = 'worker_timeout'   # the worker was lost, not the robot: set by the nodes, never simulated
#: What an episode run by the :class:`~mtmb_ros.scenario.episode.Evaluator` ends with.
EPISODE_STATUSES = (TIMEOUT, FALL, SELF_COLLISION, FORBIDDEN_WALL_CONTACT, CONTROLLER_FAILURE, INVALID_COMMAND)
#: Every status a result can carry, in a fixed order (the status codes of the dataset index it).
STATUSES = EPISODE_STATUSES + (WORKER_TIMEOUT,)


@dataclass
class EpisodeResult:
    """What one evaluation returns."""

    situation_id: int
    hands: str
    command: tuple
    fitness: float
    status: str
    reached: dict = field(default_factory=dict)     # hand -> (X, Z) wall coordinates of the first contact
    cells: Optional[tuple] = None                   # (i, j) per hand of the task, or None (no behaviour)
    events: list = field(default_factory=list)
    wall_time: float = 0.0
    outcomes: dict = None       # rule set -> outcome (fitness, status, reached, cells, event); all_rules only

    def to_dict(self):
        d = {'situation_id': self.situation_id, 'hands': self.hands, 'command': list(self.command),
             'fitness': self.fitness, 'status': self.status,
             'reached': {h: list(p) for h, p in self.reached.items()},
             'cells': None if self.cells is None else list(self.cells), 'events': list(self.events),
             'wall_time': self.wall_time}
        if self.outcomes is not None:
            d['outcomes'] = self.outcomes
        return d


def invalid_result(situation_id, hands, command, why):
    """Return the :class:`EpisodeResult` of a command that is not simulated."""
    try:
        raw = tuple(float(x) for x in np.asarray(command, dtype=float).ravel())
    except (TypeError, ValueError):
        raw = ()
    return EpisodeResult(situation_id, str(hands), raw, 0.0, INVALID_COMMAND, events=[why])
