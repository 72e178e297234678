"""Variation operators: children stay in the normalised bounds, follow their parents, and are seeded."""

import numpy as np
import pytest

from mtmb_ros.qd.variation import iso_dd, polynomial_mutation, sbx, VariationConfig, vary


def test_sbx_children_are_bounded_and_between_or_near_parents():
    rng = np.random.default_rng(0)
    x, y = np.array([0.1, 0.9, 0.0, 1.0]), np.array([0.3, 0.7, 0.02, 0.98])
    kids = np.array([sbx(x, y, 10.0, 1.0, rng) for _ in range(2000)])
    assert kids.min() >= 0.0 and kids.max() <= 1.0
    # SBX is mean-preserving and, with eta 10, puts children near one parent or the other
    assert np.all(np.abs(kids.mean(axis=0) - (x + y) / 2) < 0.01)
    near = np.minimum(np.abs(kids - x), np.abs(kids - y)) < 0.05
    assert near.mean(axis=0).min() > 0.95


def test_identical_parents_still_give_a_new_child_by_mutation():
    rng = np.random.default_rng(1)
    x = np.full(4, 0.4)
    assert np.array_equal(sbx(x, x, 10.0, 1.0, rng), x)       # crossover alone cannot move
    cfg = VariationConfig()
    kids = np.array([vary(x, x, cfg, rng) for _ in range(200)])
    assert (np.abs(kids - x).max(axis=1) > 0).mean() > 0.6    # 1 - 0.75^4 = 68% mutate at least one gene


def test_polynomial_mutation_bounds():
    rng = np.random.default_rng(2)
    for x0 in (0.0, 1.0, 0.5):
        kids = np.array([polynomial_mutation(np.full(4, x0), 20.0, 1.0, rng) for _ in range(500)])
        assert kids.min() >= 0.0 and kids.max() <= 1.0


def test_iso_dd_moves_along_the_line_and_clips():
    rng = np.random.default_rng(3)
    x, y = np.zeros(4) + 0.2, np.zeros(4) + 0.8
    kids = np.array([iso_dd(x, y, 0.0, 0.2, rng) for _ in range(500)])
    assert np.allclose(kids - kids[:, :1], 0.0)                # pure line mode: all genes move together
    assert kids.min() >= 0.0 and kids.max() <= 1.0


def test_same_seed_same_children():
    cfg = VariationConfig(operator='iso_dd')
    a = [vary([0.1] * 4, [0.6] * 4, cfg, np.random.default_rng(5)) for _ in range(2)]
    assert np.array_equal(a[0], a[1])


@pytest.mark.parametrize('bad', [{'operator': 'blx'}, {'sbx_eta': -1.0}, {'sbx_rate': 1.5}, {'eta': 3}])
def test_bad_config_raises(bad):
    with pytest.raises(ValueError):
        VariationConfig.from_dict(bad)
