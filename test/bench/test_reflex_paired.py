"""bench/reflex_paired.py: two learning curves compared situation by situation at equal budgets."""

import json

from bench_scripts import load
import numpy as np
import pytest

from mtmb_ros.reflex import candidates as cand
from mtmb_ros.studies.reflex import evaluation, heldout

reflex_paired = load('reflex_paired')


def _curve(kind, picks_by_budget, order):
    return {'kind': kind, 'key': 'k', 'family': 'talos', 'heldout_order': order,
            'points': [{'budget': b, 'train_episodes': b, 'seeds': [{'seed': 0, 'picks': p}]}
                       for b, p in picks_by_budget.items()]}


def test_only_budgets_both_curves_have_are_compared_seed_by_seed():
    sc = evaluation.Family('talos', 'config/reflex.yaml').cfg.scenario
    right = np.ones((2, 441), bool)                         # both situations D-Reflex-avoidable
    held = heldout.HeldOut(np.zeros((2, 3)), right, np.zeros((2, 256), bool), cand.grid('right', sc, 21),
                           cand.grid('both', sc, 4), 21)
    a = _curve('a', {100: {'right': '11', 'both': '00', 'hands': 'rr'},
                     200: {'right': '11', 'both': '00', 'hands': 'rr'}}, [[1, 0], [1, 1]])
    b = _curve('b', {200: {'right': '01', 'both': '00', 'hands': 'rr'}}, [[1, 0], [1, 1]])
    rows = reflex_paired.compare(a, b, held)
    assert [r['budget'] for r in rows] == [200]
    assert rows[0]['seeds'][0]['measures']['dreflex'] == {'both_save': 1, 'a_only': 1, 'b_only': 0, 'p': 1.0}


def test_curves_of_other_held_out_situations_are_refused(tmp_path):
    a = _curve('a', {}, [[1, 0]])
    b = _curve('b', {}, [[1, 1]])
    (tmp_path / 'a.json').write_text(json.dumps(a))
    (tmp_path / 'b.json').write_text(json.dumps(b))
    with pytest.raises(SystemExit, match='same held-out'):
        reflex_paired.main([str(tmp_path / 'a.json'), str(tmp_path / 'b.json')])
