"""The published reflex evaluation (results/published/reflex/) recounts from its committed outcome store.

The store holds every contact of D-Reflex's 21 x 21 right-hand grid and of the 4^4 both-hands grid on the
held-out situations (seeds 1010-1013); each published curve keeps, per budget and classifier seed, the picks
of its model on those situations, so that its three measures recount from the store alone.
"""

import glob
import json
import os

import pytest

from mtmb_ros.reflex import candidates as cand, evaluation, heldout, store

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
PUBLISHED = os.path.join(ROOT, 'results', 'published', 'reflex')
STORE = os.path.join(PUBLISHED, 'store')
CONFIG = os.path.join(ROOT, 'config', 'reflex.yaml')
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


@pytest.mark.skipif(not CURVES, reason='no curves published yet')
@pytest.mark.parametrize('path', CURVES, ids=[os.path.basename(p) for p in CURVES])
def test_a_published_curve_recounts_from_the_store(family, path):
    with open(path) as f:
        row = json.load(f)
    assert row['key'] == family.key() and not row['missing']
    recs = {}
    for seed, _ in row['heldout']:
        recs.update({(seed, i): r for i, r in store.read(STORE, family.key(), seed, 21, 4).items()})
    sc = family.cfg.scenario
    held = heldout.HeldOut.from_records([recs[tuple(k)] for k in row['heldout_order']], cand.grid('right', sc, 21),
                                        cand.grid('both', sc, 4), 21)
    assert len(held) == row['heldout_situations']
    for p in row['points']:
        for s in p['seeds']:
            assert heldout.measure(held, heldout.decode(s['picks'])) == s['measures']
