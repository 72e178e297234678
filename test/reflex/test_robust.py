"""Robust contact scores: the stencil, and a saving neighbourhood preferred to an isolated peak."""

import numpy as np
import pytest

from mtmb_ros.reflex import robust


def test_the_stencil_is_3_to_the_d_points_weighted_by_a_normalised_gaussian():
    for d in (2, 4):
        off, w = robust.stencil(d, 0.1)
        assert off.shape == (3 ** d, d) and w.shape == (3 ** d,) and w.sum() == pytest.approx(1.0)
        centre = int(np.flatnonzero((off == 0).all(axis=1))[0])
        assert w[centre] == w.max() and np.allclose(np.abs(off[off != 0]), robust.REACH * 0.1)
        one = int(np.flatnonzero((np.abs(off) > 0).sum(axis=1) == 1)[0])      # one axis moved: exp(-1.125) of it
        assert w[one] / w[centre] == pytest.approx(np.exp(-0.5 * robust.REACH ** 2))


def test_a_contact_in_a_saving_neighbourhood_beats_an_isolated_peak():
    peak, plateau = np.array([-0.5, 1.0]), np.array([0.4, 1.0])

    def probability(pts):
        p = np.where(np.abs(pts - plateau).max(axis=1) < 0.2, 0.8, 0.0)
        return np.where(np.abs(pts - peak).max(axis=1) < 1e-9, 1.0, p)
    cands = np.array([peak, plateau])
    raw = robust.scores(probability, cands, 0.0, [-0.75, 0.25], [0.75, 1.75])
    assert list(raw) == [1.0, 0.8] and int(np.argmax(raw)) == 0
    smooth = robust.scores(probability, cands, 0.1, [-0.75, 0.25], [0.75, 1.75])
    assert smooth[1] == pytest.approx(0.8) and smooth[0] < 0.5 and int(np.argmax(smooth)) == 1


def test_the_neighbourhood_stays_in_the_command_range():
    seen = []

    def probability(pts):
        seen.append(pts.copy())
        return np.ones(len(pts))
    s = robust.scores(probability, np.array([[-0.75, 1.75], [0.0, 1.0]]), 0.2, [-0.75, 0.25], [0.75, 1.75])
    pts = np.vstack(seen)
    assert len(seen) == 1 and np.allclose(s, 1.0)      # one call for all the stencils
    assert pts[:, 0].min() == -0.75 and pts[:, 1].max() == 1.75 and pts[:, 0].max() <= 0.75
    assert len(pts) == len(np.unique(pts, axis=0)) == 4 + 9      # the corner's clipped stencil has 4 points


def test_on_a_grid_of_the_stencil_reach_each_grid_point_is_scored_once():
    from mtmb_ros.reflex import candidates as cand
    grid = cand.right_grid((-0.75, 0.75), (0.25, 1.75), 11)          # 0.15 m steps: 1.5 sigma for sigma 0.1
    rng = np.random.default_rng(3)
    table = {tuple(np.round(g, 9)): v for g, v in zip(grid, rng.uniform(size=len(grid)))}
    calls = []

    def probability(pts):
        calls.append(len(pts))
        return np.array([table[tuple(np.round(q, 9))] for q in pts])
    s = robust.scores(probability, grid, 0.1, [-0.75, 0.25], [0.75, 1.75])
    assert calls == [121]
    # A neighbour is scored as the candidate it coincides with, value for value: 0.15 m from the second grid
    # column is 6e-17 m past the third, and a classifier's bin edge can sit on that coordinate.
    xs = np.unique(grid[:, 0])
    assert xs[1] + 1.5 * 0.1 > xs[2]

    def edge(pts):
        return (pts[:, 0] <= xs[2]).astype(float)
    second = np.isclose(grid[:, 0], xs[1])
    assert np.allclose(robust.scores(edge, grid, 0.1, [-0.75, 0.25], [0.75, 1.75])[second], 1.0)
    off, w = robust.stencil(2, 0.1)             # the same sum, point by point
    expect = [sum(wk * table[tuple(np.round(np.clip(g + o, [-0.75, 0.25], [0.75, 1.75]), 9))]
                  for o, wk in zip(off, w)) for g in grid]
    assert np.allclose(s, expect)
