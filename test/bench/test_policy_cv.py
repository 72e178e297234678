"""bench/policy_cv.py on the analytic family: recipes compared leaving one dense-grid seed out."""

import glob
import json
import os
import subprocess
import sys

import pytest
from ros_session import test_env as ros_test_env

from mtmb_ros.reflex import candidates as cand

SCRIPT = os.path.join(os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))), 'bench',
                      'policy_cv.py')


def test_recipes_compared_on_held_out_grid_seeds(tmp_path):
    out = tmp_path / 'policy'
    cmd = [sys.executable, SCRIPT, '--analytic', '--out', str(out), '--train-situations', '4', '--evals-per-task',
           '30', '--grids', '1500:3', '1501:3', '--grid', '5', '--both-grid', '3', '--ensemble', '2', '--view',
           'command']
    r = subprocess.run(cmd, env=ros_test_env(), capture_output=True, text=True, timeout=600, stdin=subprocess.DEVNULL)
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    row = json.loads(r.stdout.strip().splitlines()[-1])
    assert row == json.load(open(out / 'policy_cv.json')) and row['bench'] == 'policy_cv'
    recs = [json.load(open(f)) for f in sorted(glob.glob(str(out / 'test' / '*' / 's150[01]-*-g5-b3.json')))]
    assert len(recs) == 6                           # both seeds' grids, cached like bench/policy.py's
    assert row['avoidable'] == sum(any(x['right']) or any(x['both']) for x in recs)
    names = ['one seed', '2 seeds', 'one seed, smoothed', '2 seeds, smoothed']
    assert [x['recipe'] for x in row['recipes']] == names
    for x in row['recipes']:
        s = x['saved']
        assert 0 <= s['best_of'] <= s['right'] + s['both'] and max(s.values()) <= row['avoidable']
        assert x['pct_of_avoidable']['right'] == round(100.0 * s['right'] / row['avoidable'], 1)
    assert 'seed 1500 held out' in r.stdout and 'seed 1501 held out' in r.stdout
    folds = row['per_seed']                     # the folds add up to the totals, recipe by recipe
    assert set(folds) == {'1500', '1501'} and sum(v['avoidable'] for v in folds.values()) == row['avoidable']
    for x in row['recipes']:
        assert {w: sum(v['saved'][x['recipe']][w] for v in folds.values()) for w in x['saved']} == x['saved']
    # D-Reflex's avoidable: a right-hand contact whose 3 x 3 neighbourhood saves; its share is of those alone
    assert row['dreflex_avoidable'] == sum(cand.robustly_avoidable(x['right'], 5) for x in recs)
    assert row['dreflex_avoidable'] == sum(v['dreflex_avoidable'] for v in folds.values())
    for x in row['recipes']:
        assert x['saved']['dreflex_right'] <= min(x['saved']['right'], row['dreflex_avoidable'])
        assert x['pct_of_avoidable']['dreflex_right'] == (
            round(100.0 * x['saved']['dreflex_right'] / row['dreflex_avoidable'], 1) if row['dreflex_avoidable']
            else None)
        assert x['saved']['dreflex_best_of'] <= min(x['saved']['best_of'], row['dreflex_avoidable'])
        picks = x['picks']                      # one per avoidable situation; they recount the hand sets' saves
        assert len(picks) == row['avoidable']
        assert sum(p['dreflex_avoidable'] for p in picks) == row['dreflex_avoidable']
        for h in ('right', 'both'):
            assert sum(p[h]['saved'] for p in picks) == x['saved'][h]
            assert all(0.0 <= p[h]['probability'] <= 1.0 for p in picks)
        assert sum(p['right']['saved'] and p['dreflex_avoidable'] for p in picks) == x['saved']['dreflex_right']
        assert sum(p['right']['saved'] and p['patch_avoidable'] for p in picks) == x['saved']['patch_right']
        assert x['saved']['patch_best_of'] <= min(x['saved']['best_of'], row['patch_avoidable'])
    assert set(row['frequent_grid_pct']) == {'right', 'both', 'best_of', 'dreflex_right', 'dreflex_best_of',
                                             'patch_right', 'patch_best_of'}
    # D-Reflex's 15 cm patch in cells of this grid, and the situations holding a saving block of that size
    assert row['patch_avoidable'] == sum(cand.patch_avoidable(x['right'], 5, row['patch_cells']) for x in recs)
    assert row['patch_avoidable'] == sum(v['patch_avoidable'] for v in folds.values())
    assert 'the grid contact saving most' in r.stdout


def test_it_needs_two_grid_seeds(capsys):
    sys.path.insert(0, os.path.dirname(SCRIPT))
    try:
        import policy_cv
    finally:
        sys.path.pop(0)
    with pytest.raises(SystemExit):
        policy_cv.parse(['--grids', '1500:3'])
    assert '--grids needs two seeds or more' in capsys.readouterr().err


def test_the_dense_grids_alone(tmp_path):
    out = tmp_path / 'policy'
    cmd = [sys.executable, SCRIPT, '--analytic', '--out', str(out), '--train-situations', '0', '--grids', '1500:3',
           '1501:3', '1502:3', '--grid', '5', '--both-grid', '3', '--ensemble', '2', '--view', 'command', '--curve',
           '2']
    r = subprocess.run(cmd, env=ros_test_env(), capture_output=True, text=True, timeout=600, stdin=subprocess.DEVNULL)
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    row = json.loads(r.stdout.strip().splitlines()[-1])
    assert row['train_situations'] == 0 and not (out / 'train').exists()        # no archive was run
    assert len(row['recipes']) == 4 and all(x['saved']['right'] <= row['avoidable'] for x in row['recipes'])
    half, full = row['curve']                  # each fold trains on 3 of its 6 other situations, then on all 6
    assert half['share'] == 0.5 and half['grid_situations_per_fold'] == [3, 3, 3]
    assert full['grid_situations_per_fold'] == [6, 6, 6]
    assert full['best_of_pct'] == {x['recipe']: x['pct_of_avoidable']['best_of'] for x in row['recipes']}
    assert 'learning curve' in r.stdout


def test_the_frequent_grid_contact_is_the_one_saving_most_training_situations():
    sys.path.insert(0, os.path.dirname(SCRIPT))
    try:
        import policy_cv
    finally:
        sys.path.pop(0)
    recs = [{'right': [True, False, True], 'both': [False, True]},
            {'right': [True, False, False], 'both': [False, True]},
            {'right': [False, False, True], 'both': [True, True]}]
    best, hands = policy_cv.frequent_grid_contacts(recs)
    assert best == {'right': 0, 'both': 1} and hands == 'both'          # 3 saves against 2
    best, hands = policy_cv.frequent_grid_contacts(recs[:2])
    assert best == {'right': 0, 'both': 1} and hands == 'right'         # a tie goes to the right hand
