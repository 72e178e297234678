"""bench/dreflex_grid.py: D-Reflex's test set on its fine grid, and a reflex's picks there."""

import os
import sys
from types import SimpleNamespace

import numpy as np
import pytest

BENCH = os.path.join(os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))), 'bench')
sys.path.insert(0, BENCH)
import dreflex_grid  # noqa: E402, I100 (a bench module, imported from its folder)
sys.path.pop(0)


class NearestTarget:
    """A stand-in policy: the candidate nearest the situation's 'features', a target (x, z) on the wall."""

    def choose(self, x, hands, candidates):
        c = np.asarray(candidates, dtype=float)
        return SimpleNamespace(hands=hands, command=tuple(c[int(np.argmin(np.linalg.norm(c - x, axis=1)))]),
                               probability=1.0)


def grids(n):
    axis = np.linspace(-1.0, 1.0, n)
    return np.array([(a, b) for a in axis for b in axis])


def test_it_scores_picks_on_d_reflex_s_fine_rule_and_finds_the_isolated_contacts():
    fine_grid, coarse_grid = grids(5), grids(3)             # every other fine point is a coarse one
    robust = np.zeros((5, 5), bool)
    robust[1:4, 1:4] = True                                 # a saving 3 x 3 block around the centre
    isolated = np.zeros((5, 5), bool)
    isolated[0, 0] = True                                   # one saving contact, on a coarse point, no neighbour
    off = robust.copy()
    off[4, 4] = True                                        # the coarse map says otherwise at (2, 2): a mismatch
    between = np.zeros((5, 5), bool)
    between[1, 3] = True                                    # a saving fine contact between coarse ones
    sits = [(np.array([0.0, 0.0]), robust.ravel(), robust[::2, ::2].ravel(), [False]),
            (np.array([0.6, 0.6]), robust.ravel(), robust[::2, ::2].ravel(), [False]),   # see below
            (np.array([-1.0, -1.0]), isolated.ravel(), isolated[::2, ::2].ravel(), [False]),
            (np.array([0.0, 0.0]), robust.ravel(), off[::2, ::2].ravel(), [True]),
            (np.array([0.0, 0.0]), between.ravel(), between[::2, ::2].ravel(), [False])]
    out = dreflex_grid.compare(NearestTarget(), sits, fine_grid, coarse_grid, 5, 3)
    assert out['situations'] == 5 and out['mismatches'] == 1 and out['avoidable_on_fine_only'] == 1
    assert out['dreflex_avoidable'] == 3                    # the isolated one is not robust on the fine grid
    # Situation 1's target is nearest the fine point (0.5, 0.5), inside the block, and the coarse (1, 1), outside.
    assert out['right_fine_saved'] == 3 and out['right_coarse_saved'] == 2
    assert out['right_fine_pct'] == 100.0 and out['right_coarse_pct'] == 66.7
    assert out['random_fine_pct'] == round(100 * 9 / 25, 1)
    # Coarse maps: robust[::2, ::2] saves its centre alone (no 2 x 2 block), isolated its corner alone.
    assert out['issue_avoidable'] == 4 and out['isolated'] == 4 and out['isolated_robust_on_fine'] == 3
    # Fine neighbours of the saving coarse cells: the centre's 8 all save (situations 0, 1, 3); the isolated
    # corner's 3 do not; situation 3's coarse corner (1, 1) has 1 saving fine neighbour of 3, (0.5, 0.5).
    assert out['isolated_neighbours'] == [8 + 8 + 0 + 8 + 1, 8 + 8 + 3 + 8 + 3]
    assert out['isolated_neighbours_pct'] == round(100 * 25 / 30, 1)


def test_the_coarse_grid_must_lie_within_the_fine_one():
    assert dreflex_grid.parse(['--model', 'm', '--sets', '1009:20']).sets == [(1009, 20)]
    with pytest.raises(SystemExit):
        dreflex_grid.parse(['--model', 'm', '--sets', '1009:20', '--grid', '20'])
