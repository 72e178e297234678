"""The minimum-jerk path of a hand target: the pre-fault posture and, with ``scenario.reach_time``, the reach."""

from typing import Tuple

import numpy as np


def min_jerk(p0: np.ndarray, p1: np.ndarray, T: float, t: float) -> Tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Position, velocity and acceleration of a minimum-jerk path from p0 to p1 in T s, at time t."""
    if T <= 0 or t >= T:
        return p1.copy(), np.zeros(3), np.zeros(3)
    s = t / T
    d = p1 - p0
    pos = p0 + d * (10 * s ** 3 - 15 * s ** 4 + 6 * s ** 5)
    vel = d * (30 * s ** 2 - 60 * s ** 3 + 30 * s ** 4) / T
    acc = d * (60 * s - 180 * s ** 2 + 120 * s ** 3) / T ** 2
    return pos, vel, acc
