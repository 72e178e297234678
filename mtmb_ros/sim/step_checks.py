"""The compiled work around each MuJoCo step: the robot-wall pair filter, contact classification, the finite check.

The simulator (``simulator.py``) calls these once per step; each is one pass over a few dozen numbers that as
numpy calls would cost microseconds of dispatch.
"""

import math

from numba import njit
import numpy as np


@njit(cache=True)
def contact_bits(geom: np.ndarray, pair_bits: np.ndarray) -> int:
    """OR of ``pair_bits[g1, g2]`` (``1 << event``) over the contacts' geom pairs."""
    b = 0
    for k in range(geom.shape[0]):
        b |= pair_bits[geom[k, 0], geom[k, 1]]
    return b


# Contact bits of the default model (no robot self-contacts): robot-floor and robot-wall pairs only, with the
# wall on bits of its own so that a robot geom's wall pair can be switched off alone (see Simulator.step).
FLOOR_BITS, WALL_BITS = (2, 1), (8, 4)                  # (contype, conaffinity)
ROBOT_BITS, ROBOT_BITS_NO_WALL = (1 | 4, 2 | 8), (1, 2)
REACH_ARM = 2.5         # m: bound on a robot point's distance from any of its joint axes (Talos: about 1.8 m)


@njit(cache=True)
def skip_far_wall_pairs(geom_xpos: np.ndarray, geom_rbound: np.ndarray, robot: np.ndarray, wall_pos: np.ndarray,
                        wall_mat: np.ndarray, wall_half: np.ndarray, qvel: np.ndarray, dt: float, arm: float,
                        contype: np.ndarray, conaffinity: np.ndarray) -> None:
    """Switch off the wall pairs of the robot geoms that cannot touch the wall at the next step's pose.

    ``geom_xpos`` is the pose the last step collided at; the next step collides at that pose advanced by
    ``dt * qvel`` (MuJoCo's Euler and implicit integrators move qpos with the new velocity), which moves no
    point of the robot by more than ``dt (|v_base| + arm (|w_base| + sum |dq_j|))``. A geom whose bounding
    sphere stays farther than that from the wall's box has no wall contact at the next step: its pair is
    skipped, and the contacts (and so the simulation) are exactly those of the full check.
    """
    lin = math.sqrt(qvel[0] ** 2 + qvel[1] ** 2 + qvel[2] ** 2)
    turn = math.sqrt(qvel[3] ** 2 + qvel[4] ** 2 + qvel[5] ** 2)
    for i in range(6, qvel.shape[0]):
        turn += abs(qvel[i])
    reach = dt * (lin + arm * turn) + 1e-6
    for g in robot:
        d0 = geom_xpos[g, 0] - wall_pos[0]
        d1 = geom_xpos[g, 1] - wall_pos[1]
        d2 = geom_xpos[g, 2] - wall_pos[2]
        out = 0.0
        for a in range(3):            # the point in the wall's frame (xmat row-major), past the box's faces
            c = wall_mat[a] * d0 + wall_mat[3 + a] * d1 + wall_mat[6 + a] * d2
            e = abs(c) - wall_half[a]
            if e > 0.0:
                out += e * e
        if math.sqrt(out) > geom_rbound[g] + reach:
            contype[g], conaffinity[g] = 1, 2           # ROBOT_BITS_NO_WALL
        else:
            contype[g], conaffinity[g] = 5, 10          # ROBOT_BITS


@njit(cache=True)
def all_finite(a: np.ndarray, b: np.ndarray) -> bool:
    """Whether every entry of ``a`` and ``b`` is finite."""
    for x in a:
        if not np.isfinite(x):
            return False
    for x in b:
        if not np.isfinite(x):
            return False
    return True
