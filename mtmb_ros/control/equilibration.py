"""OSQP's Ruiz equilibration, computed by the controller itself (``controller.qp_scaling: cold_start``).

OSQP equilibrates the problem (Ruiz scaling) at its set-up and again at every matrix update, which costs more
than the factorisation itself on this controller's QP (about 50 of the 70 microseconds of an update).
``scaling='cold_start'`` computes the equilibration at each cold start only (the first step of an episode,
a contact switch, a retry), scales the problem itself and gives OSQP the scaled problem with its own scaling
off, so that a step's update is a refactorisation alone; ``scaling='every_step'`` is OSQP's own.
"""

from typing import Tuple

import numpy as np

MIN_SCALING, MAX_SCALING = 1e-4, 1e4        # OSQP's bounds on a Ruiz factor


def ruiz(P: np.ndarray, A: np.ndarray, g: np.ndarray, iterations: int) -> Tuple[np.ndarray, np.ndarray, float]:
    """Ruiz equilibration of ``[P A'; A 0]`` and the cost scale, as OSQP computes them (``scale_data``).

    Returns ``(D, E, c)``: the scaled problem is ``c D P D``, ``c D g``, ``E A D``, ``E lb``, ``E ub``, its
    solution ``x = D x_scaled``. Dense arrays, upper-and-lower ``P``.
    """
    n, m = A.shape[1], A.shape[0]
    D, E, c = np.ones(n), np.ones(m), 1.0
    Ps, As, gs = P.copy(), A.copy(), g.copy()
    for _ in range(iterations):
        col = np.maximum(np.abs(Ps).max(axis=0), np.abs(As).max(axis=0) if m else 0.0)
        row = np.abs(As).max(axis=1) if m else np.zeros(0)
        d = 1.0 / np.sqrt(np.clip(col, MIN_SCALING, MAX_SCALING))
        e = 1.0 / np.sqrt(np.clip(row, MIN_SCALING, MAX_SCALING))
        Ps *= d[:, None] * d[None, :]
        As *= e[:, None] * d[None, :]
        gs *= d
        D *= d
        E *= e
        # The cost scale: 1 / max(mean of P's column norms, |g|_inf), clipped (OSQP's).
        cost = max(float(np.abs(Ps).max(axis=0).mean()), float(np.abs(gs).max()) if n else 0.0)
        gamma = 1.0 / min(max(cost, MIN_SCALING), MAX_SCALING)
        Ps *= gamma
        gs *= gamma
        c *= gamma
    return D, E, c
