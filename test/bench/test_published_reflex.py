"""The published reflex evaluation (results/published/reflex/) recounts from its committed outcome store.

The store holds every contact of D-Reflex's 21 x 21 right-hand grid and of the 4^4 both-hands grid on the
held-out situations (seeds 1010-1013); each published curve keeps, per budget and classifier seed, the picks
of its model on those situations, so that its three measures recount from the store alone. The training grids
ran under the reference configuration (another QP warm start, the same task): the situations of seed 1000
simulated under both agree, as doc/reflex.md says.
"""

import glob
import json
import os

from bench_scripts import load
import pytest

from mtmb_ros.reflex import candidates as cand, published
from mtmb_ros.studies.reflex import evaluation, heldout, store

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
PUBLISHED = os.path.join(ROOT, 'results', 'published', 'reflex')
STORE = os.path.join(PUBLISHED, 'store')
CONFIG = os.path.join(ROOT, 'config', 'reflex.yaml')
GRID_CONFIG = os.path.join(ROOT, 'config', 'reference-c98cd11.yaml')
HELD_OUT = ((1010, 20), (1011, 20), (1012, 20), (1013, 20))
CURVES = sorted(glob.glob(os.path.join(PUBLISHED, 'curves-*.json')))


@pytest.fixture(scope='module')
def family():
    return evaluation.Family('talos', CONFIG)


def test_the_store_holds_every_held_out_grid_and_enough_dreflex_avoidable_situations(family):
    robust = 0
    for seed, n in HELD_OUT:
        recs = store.read(STORE, family.key(), seed, 21, 4)
        assert sorted(recs) == list(range(n)), f'seed {seed}'
        for r in recs.values():
            assert len(r['right']) == 441 and len(r['both']) == 256
            robust += cand.robustly_avoidable(r['right'], 21)
    assert robust >= 60                      # the floor for D-Reflex's measure


def test_the_training_grids_configuration_gives_the_held_out_configurations_outcomes(family):
    import numpy as np
    ref = store.read(STORE, evaluation.Family('talos', GRID_CONFIG).key(), 1000, 11, 4)
    new = store.read(STORE, family.key(), 1000, 11, 4)
    assert sorted(new) == list(range(6)) and set(new) <= set(ref)
    differ = {h: sum(a != b for i in new for a, b in zip(new[i][h], ref[i][h])) for h in ('right', 'both')}
    assert differ == {'right': 0, 'both': 8}                      # of 726 and 1,536 contacts
    assert max(np.abs(np.subtract(new[i]['features'], ref[i]['features'])).max() for i in new) < 1e-5


@pytest.mark.skipif(not CURVES, reason='no curves published yet')
@pytest.mark.parametrize('path', CURVES, ids=[os.path.basename(p) for p in CURVES])
def test_a_published_curve_recounts_from_the_store(family, path):
    with open(path) as f:
        row = json.load(f)
    assert row['key'] == family.key() and not row['missing']
    held = _held_out(family, row)
    assert len(held) == row['heldout_situations']
    for p in row['points']:
        for s in p['seeds']:
            assert heldout.measure(held, heldout.decode(s['picks'])) == s['measures']


@pytest.mark.skipif(not published.model_path(), reason='no served model published yet')
def test_the_served_model_is_the_one_measured_and_recounts_its_held_out_picks(family):
    # reflex-both.joblib is the mixed set's model of its largest budget, classifier seed 0: asked again on the
    # stored held-out grids (its own candidates), it makes the picks its curve published.
    from mtmb_ros.reflex.model import load_model
    with open(os.path.join(PUBLISHED, 'curves-both.json')) as f:
        row = json.load(f)
    held = _held_out(family, row)
    m = load_model(published.model_path())
    assert m.meta['train_situations'] == row['points'][-1]['train_situations']
    assert heldout.encode(heldout.picks(m, held)) == row['points'][-1]['seeds'][0]['picks']


def _held_out(family, row):
    """Return the held-out situations of a published curve, in its order, from the store."""
    return heldout.from_store(STORE, family.key(), row['heldout_order'], family.cfg.scenario)


PAIRED = sorted(glob.glob(os.path.join(PUBLISHED, 'paired-*.json')))


@pytest.mark.skipif(not PAIRED, reason='no paired comparison published yet')
@pytest.mark.parametrize('path', PAIRED, ids=[os.path.basename(p) for p in PAIRED])
def test_a_published_paired_comparison_recounts_from_the_curves_and_the_store(family, path):
    with open(path) as f:
        published_row = json.load(f)
    curves = {}
    for kind in (published_row['a'], published_row['b']):
        with open(os.path.join(PUBLISHED, f'curves-{kind}.json')) as f:
            curves[kind] = json.load(f)
    a, b = curves[published_row['a']], curves[published_row['b']]
    assert load('reflex_paired').compare(a, b, _held_out(family, a)) == published_row['budgets']
