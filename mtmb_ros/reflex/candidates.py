"""Dense contact grids over the command space, and what it means that a contact saves a task.

A contact *saves* a task when the episode reaches f_max with every hand of the task on the wall (a solution in
the paper's sense: it has a behaviour). The grids are those of ``bench/fidelity.py``: G x G right-hand targets
over X x Z, and B^4 both-hands targets.
"""

import itertools
from typing import Optional, Sequence, Tuple, TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from mtmb_ros.scenario.situation import ScenarioConfig


def right_grid(command_x: Sequence[float], command_z: Sequence[float], n: int) -> np.ndarray:
    """Return the ``n`` x ``n`` right-hand commands (X, Z) over the ranges, X-major, shape (n^2, 2)."""
    xs, zs = _axis(command_x, n), _axis(command_z, n)
    return np.array([(x, z) for x in xs for z in zs], dtype=float).reshape(-1, 2)


def both_grid(command_x: Sequence[float], command_z: Sequence[float], n: int) -> np.ndarray:
    """Return the ``n``^4 both-hands commands (X1, Z1, X2, Z2) over the ranges, shape (n^4, 4)."""
    xs, zs = _axis(command_x, n), _axis(command_z, n)
    return np.array(list(itertools.product(xs, zs, xs, zs)), dtype=float).reshape(-1, 4)


def _axis(bounds: Sequence[float], n: int) -> np.ndarray:
    return np.linspace(float(bounds[0]), float(bounds[1]), int(n))


def grid(hands: str, scenario: 'ScenarioConfig', n: int) -> np.ndarray:
    """Return the grid of ``hands`` ('right' or 'both') over a scenario config's command ranges."""
    make = right_grid if hands == 'right' else both_grid
    return make(scenario.command_x, scenario.command_z, n)


def robust_cells(saved: Sequence[bool], n: int) -> np.ndarray:
    """Return the right-hand grid's cells whose 3 x 3 neighbourhood all saves (an (n, n) bool map, X-major).

    D-Reflex's test set (resibots/d-reflex, ``prepare_test_set`` in ``python/scripts/22_04_20(NN_training).py``)
    keeps a situation only when this min-pooled map, clipped at the grid's edges, has a saving cell: a situation
    counts as avoidable there when some contact saves with all its neighbours, not when one isolated contact does.
    """
    m = np.asarray(saved, dtype=bool).reshape(n, n)
    pad = np.pad(m, 1, mode='edge')          # the clipped window: an edge cell's missing neighbours are itself
    return np.logical_and.reduce([pad[i:i + n, j:j + n] for i in range(3) for j in range(3)])


def robustly_avoidable(saved: Sequence[bool], n: int) -> bool:
    """Whether a right-hand grid outcome is avoidable in D-Reflex's sense (:func:`robust_cells`)."""
    return bool(robust_cells(saved, n).any())


DREFLEX_PATCH = 0.15        # m: the width of D-Reflex's 3 x 3 window on its grid (3 X steps of 7.5 cm)


def dreflex_patch_cells(scenario: 'ScenarioConfig', n: int) -> int:
    """Return the side in cells of a block of ``n`` x ``n`` right-hand grid that spans D-Reflex's 15 cm patch."""
    step = (float(scenario.command_x[1]) - float(scenario.command_x[0])) / (int(n) - 1)
    return max(1, int(round(DREFLEX_PATCH / step)) + 1)


def patch_avoidable(saved: Sequence[bool], n: int, k: int) -> bool:
    """Whether some ``k`` x ``k`` block of adjacent right-hand grid cells all saves (no clipping at the edges).

    D-Reflex's 3 x 3 window is of its 21 x 21 grid (7.5 cm x 6.25 cm steps): a saving patch about 15 cm wide.
    On an 11 x 11 grid over the same ranges (15 cm steps) its 3 x 3 window is a 45 cm patch, so the patch of
    D-Reflex's physical size is a 2 x 2 block here (``k`` = 2), sampled at 4 points where D-Reflex had 9.
    """
    m = np.asarray(saved, dtype=bool).reshape(n, n)
    if not 1 <= k <= n:
        raise ValueError(f'a patch of {k} x {k} cells does not fit an {n} x {n} grid')
    return bool(np.logical_and.reduce([m[i:n - k + 1 + i, j:n - k + 1 + j] for i in range(k) for j in range(k)]).any())


def saves(fitness: float, cells: Optional[Tuple[int, ...]], f_max: float) -> bool:
    """Return True when an outcome saves its task: f_max reached and every hand of the task on the wall."""
    return bool(fitness >= f_max - 1e-9 and cells is not None)
