"""The contact grids, and D-Reflex's robust avoidability over the right-hand grid."""

import numpy as np
import pytest

from mtmb_ros.reflex import candidates as cand


def test_the_right_grid_is_x_major():
    g = cand.right_grid((-0.75, 0.75), (0.25, 1.75), 3)
    assert g.shape == (9, 2) and np.allclose(g[:3, 0], -0.75) and np.allclose(g[:3, 1], [0.25, 1.0, 1.75])


def test_a_cell_is_robust_when_its_whole_clipped_window_saves():
    m = np.zeros((5, 5), bool)
    m[0:2, 0:2] = True                      # a 2 x 2 blob in a corner: only the corner has its window inside
    assert np.argwhere(cand.robust_cells(m.ravel(), 5)).tolist() == [[0, 0]]
    m = np.zeros((5, 5), bool)
    m[1:4, 1:4] = True                      # a 3 x 3 blob inside: its centre alone
    assert np.argwhere(cand.robust_cells(m.ravel(), 5)).tolist() == [[2, 2]]


def test_an_isolated_saving_contact_is_avoidable_but_not_robustly():
    m = np.zeros(25, bool)
    m[12] = True
    assert m.any() and not cand.robustly_avoidable(m, 5)
    assert cand.robustly_avoidable(np.ones(25, bool), 5)


def test_it_is_d_reflex_s_min_pool_with_clipped_windows():
    rng = np.random.default_rng(0)
    for _ in range(50):
        t = rng.random((7, 7)) < 0.7
        want = np.array([[t[max(0, z - 1):z + 2, max(0, x - 1):x + 2].min() for x in range(7)] for z in range(7)])
        assert (cand.robust_cells(t.ravel(), 7) == want).all()


def test_a_patch_is_a_block_of_adjacent_saving_cells():
    m = np.zeros((5, 5), bool)
    m[3:5, 0:2] = True                                      # a 2 x 2 block in a corner
    assert cand.patch_avoidable(m.ravel(), 5, 2) and not cand.patch_avoidable(m.ravel(), 5, 3)
    assert cand.patch_avoidable(m.ravel(), 5, 1) == m.any()
    m[:] = False
    m[0, 0] = m[1, 1] = m[0, 1] = True                      # three of a block: no patch
    assert not cand.patch_avoidable(m.ravel(), 5, 2)
    rng = np.random.default_rng(3)
    for _ in range(50):                                     # against the plain loop over every block
        t = rng.random((6, 6)) < 0.6
        want = any(t[i:i + 2, j:j + 2].all() for i in range(5) for j in range(5))
        assert cand.patch_avoidable(t.ravel(), 6, 2) == want
    # D-Reflex's clipped 3 x 3 rule asks at least a 2 x 2 block (a corner's window), so it implies one.
    for _ in range(50):
        t = rng.random(36) < 0.7
        assert not cand.robustly_avoidable(t, 6) or cand.patch_avoidable(t, 6, 2)
    with pytest.raises(ValueError, match='does not fit'):
        cand.patch_avoidable(np.ones(25, bool), 5, 6)
