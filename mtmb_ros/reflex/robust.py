"""Robust contact scores: a contact is worth what is predicted around it, not at it alone.

The controller does not put a hand exactly where it is told, and a classifier's probabilities over a dense grid
are noisy: the single best-scored contact is often an isolated peak, where the robot is saved only if the hand
lands on that very spot. Scoring each candidate by the Gaussian-weighted mean of the predicted probabilities at
the candidate and at its neighbours ``c + delta``, ``delta`` in {-r, 0, r}^d with r = 1.5 sigma (a 3^d stencil,
clipped to the command range as a hand cannot be sent beyond it), prefers contacts in a saving neighbourhood.
On the dense grids of five situation seeds (leave one seed out), sigma = 0.1 m on the right hand's 15 cm grid
raised the share of avoidable falls its contact avoided by 4-6 points for every classifier compared.
"""

import itertools
from typing import Callable, Tuple

import numpy as np
from numpy.typing import ArrayLike

#: The stencil's half-width in units of sigma: the neighbours weigh exp(-1.125) of the centre each axis.
REACH = 1.5


def stencil(d: int, sigma: float) -> Tuple[np.ndarray, np.ndarray]:
    """Return the offsets (3^d, d) and their normalised Gaussian weights (3^d,) for a command of ``d`` values."""
    r = REACH * float(sigma)
    offsets = np.array(list(itertools.product((-r, 0.0, r), repeat=d)), dtype=float).reshape(-1, d)
    w = np.exp(-0.5 * (offsets ** 2).sum(axis=1) / sigma ** 2)
    return offsets, w / w.sum()


def scores(probability: Callable[[np.ndarray], np.ndarray], commands: ArrayLike, sigma: float,
           lower: ArrayLike, upper: ArrayLike) -> np.ndarray:
    """Return the robust score of each command (rows of ``commands``); ``sigma`` <= 0: the probability itself.

    ``probability`` maps commands (n, d) to P(saved) (n,); ``lower`` and ``upper`` bound each value of a command.
    The stencil's points of all commands are scored in one call, each distinct point once (points within 1e-9 m
    are one, and one within 1e-9 m of a candidate is scored as that candidate): on a grid whose step is the
    stencil's reach (1.5 sigma), the neighbours of a candidate are other candidates, and the grid's 3^d-fold
    stencil costs what the grid itself costs.
    """
    c = np.asarray(commands, dtype=float)
    if sigma <= 0:
        return np.asarray(probability(c), dtype=float)
    n, d = c.shape
    offsets, w = stencil(d, sigma)
    pts = np.clip(c[:, None, :] + offsets[None, :, :], np.asarray(lower, dtype=float),
                  np.asarray(upper, dtype=float)).reshape(-1, d)
    # A point within 1e-9 m of a candidate is that candidate, value for value: gradient boosting's bin edges can
    # sit on a grid coordinate, and a neighbour 1e-16 m off it would fall in the other bin than the candidate.
    both = np.vstack([c, pts])
    _, first, back = np.unique(np.round(both, 9), axis=0, return_index=True, return_inverse=True)
    p = np.asarray(probability(both[first]), dtype=float)[np.ravel(back)[n:]].reshape(n, len(w))
    return p @ w
