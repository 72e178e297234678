"""A command: the wall target (X, Z) of each hand of a task, and its validation before anything is simulated."""

from typing import Any, Dict, Optional, Sequence, Tuple

import numpy as np

from mtmb_ros.scenario.situation import ScenarioConfig
from mtmb_ros.sim.scene import Wall

#: The hands a task commands: 'right' (X, Z) or 'both' (X, Z of the right hand, then of the left).
HANDS_OF_TASK = {'right': ('right',), 'both': ('right', 'left')}


def check_command(command: Any, hands: str,
                  scenario: ScenarioConfig) -> Tuple[Optional[Tuple[float, ...]], Optional[str]]:
    """Return the validated command as a float tuple (right-hand tasks keep the first two values), or a reason."""
    if hands not in HANDS_OF_TASK:
        return None, f"hands must be 'right' or 'both', got {hands!r}"
    try:
        c = np.asarray(command, dtype=float).ravel()
    except (TypeError, ValueError):
        return None, 'command is not numeric'
    need = 2 if hands == 'right' else 4
    if c.size not in ((2, 4) if hands == 'right' else (4,)):
        return None, f'a {hands!r} command has {need} values (X, Z per hand), got {c.size}'
    c = c[:need]
    if not np.isfinite(c).all():
        return None, 'command has NaN or infinite values'
    lo, hi = scenario.command_bounds(hands)
    if np.any(c < lo - 1e-12) or np.any(c > hi + 1e-12):
        return None, f'command {c.tolist()} is outside the bounds {lo.tolist()} .. {hi.tolist()}'
    return tuple(float(x) for x in c), None


def hand_targets(wall: Wall, hands: str, command: Sequence[float], offset: float) -> Dict[str, np.ndarray]:
    """Return the world target of each hand of a task: its command (X, Z) on ``wall``, ``offset`` m in front."""
    return {h: wall.to_world(command[2 * i], command[2 * i + 1], offset) for i, h in enumerate(HANDS_OF_TASK[hands])}
