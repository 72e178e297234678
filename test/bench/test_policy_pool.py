"""bench/policy_pool.py: held-out sets of one model pooled, with the paired test over all their situations."""

import json
import os
import subprocess
import sys

import pytest

from mtmb_ros.studies.reflex.policy_report import pct, uncertainty

BENCH = os.path.join(os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))), 'bench')
sys.path.insert(0, BENCH)
import policy_pool  # noqa: E402, I100 (a bench module, imported from its folder)
sys.path.pop(0)


def curve_point(situations, saved, n):
    """Return a learning-curve entry whose model saves ``saved`` of ``n`` avoidable situations (both: none)."""
    return {'train_situations': situations, 'right': pct(saved, n), 'both': 0.0,
            'best_of': pct(saved, n)}


def row(seed, saves, random_pct, curve=None):
    """Return a policy.json row of a held-out set whose avoidable situations had (learned, frequent) ``saves``."""
    per = [{'situation': i, 'learned': a, 'frequent': b} for i, (a, b) in enumerate(saves)]
    n = len(saves)
    curve = curve or [curve_point(100, sum(a for a, _ in saves), n)]
    return {'learning_curve': curve, 'test_seed': seed, 'test_situations': n + 1, 'avoidable': n,
            'train_situations': 100, 'train_episodes': 25000, 'grid': 11, 'both_grid': 4, 'grid_validation': None,
            'random_pct': random_pct, 'frequent_pct': pct(sum(b for _, b in saves), n),
            'avoided_pct_of_avoidable': {'best_of': pct(sum(a for a, _ in saves), n)},
            'uncertainty': uncertainty([a for a, _ in saves], [b for _, b in saves]), 'per_situation': per}


def test_pooling_counts_every_avoidable_situation_once():
    a = row(1002, [(True, False), (True, True), (False, False)], 20.0)
    b = row(1003, [(True, False), (True, False), (False, True), (True, True)], 13.0)
    out = policy_pool.pool([a, b])
    assert out['test_seeds'] == [1002, 1003] and out['avoidable'] == 7 and out['test_situations'] == 9
    assert out['learned_pct'] == 71.4 and out['frequent_pct'] == 42.9       # 5 and 3 of 7
    assert out['random_pct'] == round((20.0 * 3 + 13.0 * 4) / 7, 1)
    assert (out['learned_only'], out['frequent_only']) == (3, 1) and out['paired_p'] == 0.625


def test_d_reflex_s_test_sets_pool_when_every_set_flags_them():
    a = row(1002, [(True, False), (True, True), (False, False)], 20.0)
    b = row(1003, [(True, False), (False, True)], 13.0)
    assert 'dreflex' not in policy_pool.pool([a, b])      # files written before the flags: pooled as before
    flags = [(True, True, True), (False, True, True), (True, False, True), (False, False, False), (True, True, True)]
    for p, (right, dreflex, patch) in zip(a['per_situation'] + b['per_situation'], flags):
        p.update(right=right, dreflex=dreflex, patch=patch)
    d = policy_pool.pool([a, b])['dreflex']
    # dreflex: situations 1002/0, 1002/1, 1003/1 (right saves 1002/0 and 1003/1; learned 1002/0, 1002/1)
    assert d['dreflex'] == {'avoidable': 3, 'right_pct': 66.7, 'best_of_pct': 66.7, 'frequent_pct': 66.7,
                            'right_ci95': uncertainty([True, False, True], [])['best_of_ci95']}
    assert d['patch']['avoidable'] == 4 and d['patch']['right_pct'] == 75.0 and d['patch']['best_of_pct'] == 50.0
    del b['per_situation'][0]['patch']
    assert policy_pool.pool([a, b])['dreflex']['patch'] is None


def test_a_pool_can_keep_a_set_s_later_situations_only():
    a = row(1002, [(True, False), (True, True), (False, False)], 20.0)
    b = row(1003, [(True, False), (False, True)], 13.0)
    out = policy_pool.pool([a, b], {1002: 1})          # 1002's situation 0 was seen before: left out
    assert out['from'] == {'1002': 1} and out['avoidable'] == 4 and out['test_situations'] == (4 - 1) + 3
    assert out['learned_pct'] == 50.0 and out['frequent_pct'] == 50.0      # 1002/1, 1003/0; 1002/1, 1003/1
    assert out['random_pct'] is None and out['learning_curve'] == [] and out['curve_fit'] is None
    assert 'from' not in policy_pool.pool([a, b])
    with pytest.raises(ValueError, match='no set holds'):
        policy_pool.pool([a, b], {1009: 3})
    with pytest.raises(SystemExit):
        policy_pool.parse(['x.json', '--from', '1002'])


def test_the_learning_curves_pool_by_counts_and_fit_a_line_in_log_situations():
    # 10 avoidable situations in each set; pooled 4, 6 and 8 of 20 at 25, 50 and 100 situations: 10 points a
    # doubling, so 75% is 3.5 doublings past 100 (1131.4 situations). Sizes one set lacks are left out.
    saves = [(True, False)] * 4 + [(False, False)] * 6
    a = row(1002, saves, 10.0, [curve_point(25, 1, 10), curve_point(50, 3, 10), curve_point(100, 4, 10)])
    b = row(1003, saves, 10.0, [curve_point(25, 3, 10), curve_point(40, 5, 10), curve_point(50, 3, 10),
                                curve_point(100, 4, 10)])
    out = policy_pool.pool([a, b])
    assert [(c['train_situations'], c['best_of'], c['both']) for c in out['learning_curve']] == [
        (25, 20.0, 0.0), (50, 30.0, 0.0), (100, 40.0, 0.0)]
    assert out['curve_fit'] == {'points_per_doubling': 10.0, 'goal_pct': 75.0, 'situations_at_goal': 1132}
    flat = [curve_point(25, 4, 10), curve_point(50, 4, 10), curve_point(100, 3, 10)]
    assert policy_pool.pool([row(1002, saves, 10.0, flat), row(1003, saves, 10.0, flat)])['curve_fit'][
        'situations_at_goal'] is None                                   # a falling line never reaches it
    assert policy_pool.pool([row(1002, saves, 10.0), row(1003, saves, 10.0)])['curve_fit'] is None  # one size


def test_the_classifier_seeds_pool_per_seed():
    a, b = row(1002, [(True, False), (False, False)], 10.0), row(1003, [(True, True), (True, False)], 10.0)
    assert policy_pool.pool([a, b])['seed_spread'] is None                  # one seed: nothing to spread
    seeds = {1002: [[True, False, True], [False, False, True]], 1003: [[True, True, False], [True, False, False]]}
    for r in (a, b):
        by_seed = seeds[r['test_seed']]
        for p, s in zip(r['per_situation'], by_seed):
            p['learned_by_seed'] = s
    assert policy_pool.pool([a, b])['seed_spread'] == {'seeds': 3, 'best_of': [75.0, 25.0, 50.0], 'median': 50.0,
                                                       'min': 25.0, 'max': 75.0}


def test_what_cannot_be_pooled_is_refused():
    a = row(1002, [(True, False)], 20.0)
    with pytest.raises(ValueError, match='appears twice'):
        policy_pool.pool([a, a])
    other = dict(row(1003, [(True, False)], 20.0), train_situations=90)
    with pytest.raises(ValueError, match='train_situations differs'):
        policy_pool.pool([a, other])
    old = {k: v for k, v in row(1003, [(True, False)], 20.0).items() if k != 'per_situation'}
    with pytest.raises(ValueError, match='seed 1003 has no per_situation'):
        policy_pool.pool([a, old])


def test_the_script_prints_each_set_and_the_pool(tmp_path):
    files = []
    for seed, saves in ((1002, [(True, False), (False, False)]), (1003, [(True, True)])):
        files.append(tmp_path / f'p{seed}.json')
        files[-1].write_text(json.dumps(row(seed, saves, 10.0)))
    r = subprocess.run([sys.executable, os.path.join(BENCH, 'policy_pool.py')] + [str(f) for f in files],
                       capture_output=True, text=True, timeout=120, stdin=subprocess.DEVNULL)
    assert r.returncode == 0, r.stderr
    lines = r.stdout.strip().splitlines()
    assert lines[0].startswith('seed 1002: 2 avoidable') and lines[1].startswith('seed 1003: 1 avoidable')
    assert lines[2].startswith('pooled: 3 avoidable of 5; learned 66.7')
    assert json.loads(lines[-1])['bench'] == 'policy_pool'
