"""The reflex's classifiers: the constant prior, the seed ensemble, fitting by name."""

import numpy as np
import pytest

from mtmb_ros.reflex import estimators as est


def _data(n=400, seed=0):
    rng = np.random.default_rng(seed)
    x = rng.uniform(-1, 1, size=(n, 2))
    y = (x[:, 0] + 0.3 * rng.normal(size=n) > 0).astype(int)
    return x, y


def test_an_ensemble_is_the_mean_of_its_members_fitted_with_other_seeds():
    x, y = _data()
    e = est.fit('mlp', x, y, seed=1, ensemble=3)
    assert isinstance(e, est.Ensemble) and len(e.members) == 3
    # Seeds 3, 4, 5 for ensemble 1 of size 3: never those of ensemble 0 (0, 1, 2).
    seeds = [m.steps[-1][1].random_state for m in e.members]
    assert seeds == [3, 4, 5]
    p = e.predict_proba(x[:7])
    mean = np.mean([m.predict_proba(x[:7])[:, 1] for m in e.members], axis=0)
    assert p.shape == (7, 2) and np.allclose(p[:, 1], mean) and np.allclose(p.sum(axis=1), 1.0)
    assert not np.allclose(e.members[0].predict_proba(x[:7]), e.members[1].predict_proba(x[:7]))
    single = est.fit('hgb', x, y, seed=2)
    assert single.random_state == 2 and not isinstance(single, est.Ensemble)


def test_one_class_gives_its_prior_and_bad_arguments_are_refused():
    x, _ = _data(20)
    c = est.fit('hgb', x, np.ones(20, dtype=int), ensemble=4)
    assert isinstance(c, est.Constant) and np.allclose(c.predict_proba(x)[:, 1], 1.0)
    with pytest.raises(ValueError, match='ensemble must be >= 1'):
        est.fit('hgb', x, np.arange(20) % 2, ensemble=0)
    with pytest.raises(ValueError, match='at least one member'):
        est.Ensemble([])
    with pytest.raises(ValueError, match="unknown estimator 'forest'"):
        est.make_estimator('forest')
