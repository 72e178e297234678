"""The contact grids, and D-Reflex's robust avoidability over the right-hand grid."""

import numpy as np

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
