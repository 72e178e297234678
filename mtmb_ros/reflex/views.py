"""What a hand set's classifier sees: its inputs, built from the situation features and the command.

- ``situation``: every situation feature (posture, base pose, wall), then the command;
- ``command``: the command alone (a contact that saves whatever the situation: the learned "most frequent");
- ``reach``: the command, and the command minus where the commanded hands are on the wall at the fault
  (:mod:`.reach`): how far each arm must go, in the wall's axes;
- ``reach_wall``: ``reach`` and the wall's distance and angle.

With tens of training situations the 40-odd situation features let a classifier tell the training situations
apart rather than learn what saves: grouped validation of ``situation`` is no better than the constant prior
on the right hand, and the reach views rank a situation's contacts better. :func:`mtmb_ros.reflex.training.train`
chooses the view by grouped validation. The reach views need Talos features (a posture).
"""

from typing import List, Optional, Sequence

import numpy as np
from numpy.typing import ArrayLike

from . import reach
from .features import WALL_NAMES

VIEWS = ('situation', 'command', 'reach', 'reach_wall')


def available(feature_names: Sequence[str]) -> List[str]:
    """Return the views that can be built from ``feature_names`` (the reach views need a Talos posture)."""
    return list(VIEWS) if reach.has_posture(feature_names) else ['situation', 'command']


def inputs(view: str, features: ArrayLike, commands: ArrayLike, feature_names: Sequence[str],
           hands_on_wall: Optional[ArrayLike] = None) -> np.ndarray:
    """Return the classifier inputs of ``view`` for commands (N, 2 or 4) in situations ``features`` (N, F).

    ``features`` may be one situation's vector (F,), shared by every command. ``hands_on_wall`` (N, 4) or (4,),
    the hands' wall positions of each row (:func:`reach.hands_on_wall`), saves recomputing them.
    """
    c = np.asarray(commands, dtype=float)
    c = c.reshape(-1, c.shape[-1]) if c.ndim else c.reshape(1, -1)
    n, d = c.shape
    if d not in (2, 4):
        raise ValueError(f'a command has 2 (right hand) or 4 (both hands) values, got {d}')
    x = np.asarray(features, dtype=float)
    if x.ndim == 1:
        x = np.broadcast_to(x, (n, x.size))
    if view == 'situation':
        return np.hstack([x, c])
    if view == 'command':
        return c.copy()
    if view not in VIEWS:
        raise ValueError(f'unknown view {view!r}; known: {", ".join(VIEWS)}')
    if hands_on_wall is None:
        rows = np.unique(x, axis=0, return_inverse=True)
        hw = np.array([reach.hands_on_wall(r, feature_names) for r in rows[0]])[rows[1].ravel()]
    else:
        hw = np.broadcast_to(np.asarray(hands_on_wall, dtype=float), (n, 4))
    out = [c, c - hw[:, :d]]           # right hand (X, Z), then the left hand's for both-hands commands
    if view == 'reach_wall':
        nw = len(WALL_NAMES)
        out.append(x[:, -nw:])
    return np.hstack(out)
