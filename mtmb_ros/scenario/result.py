"""The outcome of an episode: :class:`EpisodeResult` and the statuses it ends with.

The statuses are defined in :mod:`mtmb_ros.statuses` (below the simulator, which names them too) and
re-exported here.
"""

from dataclasses import dataclass, field
from typing import Any, Dict, List, Optional, Tuple

import numpy as np

from mtmb_ros.statuses import (CONTROLLER_FAILURE, EPISODE_STATUSES, FALL, FORBIDDEN_WALL_CONTACT,  # noqa: F401
                               INVALID_COMMAND, SELF_COLLISION, STATUSES, TIMEOUT, WORKER_TIMEOUT)


@dataclass
class EpisodeResult:
    """What one evaluation returns."""

    situation_id: int
    hands: str
    command: Tuple[float, ...]
    fitness: float
    status: str
    # hand -> (X, Z) wall coordinates of the first contact
    reached: Dict[str, Tuple[float, ...]] = field(default_factory=dict)
    cells: Optional[Tuple[int, ...]] = None         # (i, j) per hand of the task, or None (no behaviour)
    events: List[str] = field(default_factory=list)
    wall_time: float = 0.0
    # rule set -> outcome (fitness, status, reached, cells, event); all_rules only
    outcomes: Optional[Dict[str, Dict[str, Any]]] = None

    def to_dict(self) -> Dict[str, Any]:
        """Return the result as a plain (JSON-able) dict."""
        d: Dict[str, Any] = {
            'situation_id': self.situation_id, 'hands': self.hands, 'command': list(self.command),
            'fitness': self.fitness, 'status': self.status,
            'reached': {h: list(p) for h, p in self.reached.items()},
            'cells': None if self.cells is None else list(self.cells), 'events': list(self.events),
            'wall_time': self.wall_time}
        if self.outcomes is not None:
            d['outcomes'] = self.outcomes
        return d


def invalid_result(situation_id: int, hands: Any, command: Any, why: Optional[str]) -> EpisodeResult:
    """Return the :class:`EpisodeResult` of a command that is not simulated (``why``: the reason, if any)."""
    try:
        raw = tuple(float(x) for x in np.asarray(command, dtype=float).ravel())
    except (TypeError, ValueError):
        raw = ()
    return EpisodeResult(situation_id, str(hands), raw, 0.0, INVALID_COMMAND, events=[why] if why else [])
