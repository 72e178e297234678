"""bench/policy.py end to end on the analytic family: training runs, held-out grids, the table, the JSON line."""

import glob
import json
import os
import subprocess
import sys

from proc_tools import assert_workers_die_with
import pytest
from ros_session import test_env as ros_test_env

from mtmb_ros.reflex import candidates as cand
from mtmb_ros.studies.reflex import policy_report
from mtmb_ros.studies.reflex.bench_args import parse_policy

SCRIPT = os.path.join(os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))), 'bench',
                      'policy.py')
KEYS = {'bench', 'train_situations', 'train_episodes', 'test_situations', 'avoidable', 'avoided_pct_of_avoidable',
        'random_pct', 'frequent_pct'}


def test_policy_pipeline_on_the_analytic_family(tmp_path):
    out = tmp_path / 'policy'
    cmd = [sys.executable, SCRIPT, '--analytic', '--out', str(out), '--train-situations', '6', '--chunk', '3',
           '--evals-per-task', '30', '--test-situations', '5', '--grid', '5', '--both-grid', '3', '--curve', '2',
           '--jobs', '1', '--estimator', 'hgb', '--save-model', str(out / 'reflex.joblib'),
           '--publish', str(out / 'pub')]
    r = subprocess.run(cmd, env=ros_test_env(), capture_output=True, text=True, timeout=600, stdin=subprocess.DEVNULL)
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    line = json.loads(r.stdout.strip().splitlines()[-1])
    assert set(line) == KEYS and line['bench'] == 'policy'
    assert line['train_situations'] == 6 and line['train_episodes'] == 360 and line['test_situations'] == 5
    assert set(line['avoided_pct_of_avoidable']) == {'right', 'both', 'best_of'}
    full = json.load(open(out / 'policy.json'))
    assert [c['train_situations'] for c in full['learning_curve']] == [3, 6] and full['family'] == 'analytic'
    # --curve alone: shares of the situations, each with the episodes behind it (the first chunk's 3 x 2 x 30).
    assert [c['train_episodes'] for c in full['learning_curve']] == [180, 360]
    assert not any('budget' in c for c in full['learning_curve'])
    assert full['learning_curve_by']['shares'] == 2 and full['learning_curve_by']['budgets'] is None
    assert '3 situations (180 episodes): ' in r.stdout
    assert full['test_episodes'] >= 5 * (25 + 81) and 'learned reflex' in r.stdout
    per = full['per_situation']              # the avoidable ones, in order, with what saved each
    assert len(per) == line['avoidable'] and [p['situation'] for p in per] == sorted(p['situation'] for p in per)
    assert round(100.0 * sum(p['learned'] for p in per) / len(per), 1) == line['avoided_pct_of_avoidable']['best_of']
    assert round(100.0 * sum(p['frequent'] for p in per) / len(per), 1) == line['frequent_pct']
    u = full['uncertainty']                   # paired over the avoidable situations: each saved by one only
    assert u['learned_only'] + u['frequent_only'] <= line['avoidable'] and 0.0 <= u['paired_p'] <= 1.0
    lo, hi = u['best_of_ci95']
    assert lo <= line['avoided_pct_of_avoidable']['best_of'] <= hi
    lo, hi = u['frequent_ci95']
    assert lo <= line['frequent_pct'] <= hi and '95% intervals' in r.stdout
    held = [json.load(open(f)) for f in sorted(glob.glob(str(out / 'test' / '*' / 's1000-*-g5-b3.json')))]
    d = full['dreflex']                       # D-Reflex's avoidable: a right contact whose 3 x 3 neighbours save
    assert len(held) == 5 and d['avoidable'] == sum(cand.robustly_avoidable(x['right'], 5) for x in held)
    for k in ('right_pct', 'frequent_right_pct'):
        assert (d[k] is None) if not d['avoidable'] else any(
            d[k] == round(100.0 * j / d['avoidable'], 1) for j in range(d['avoidable'] + 1))
    assert "D-Reflex's avoidable" in r.stdout
    # The per-situation flags recount both of D-Reflex's shares: its 3 x 3 window, and a block of its 15 cm.
    per, pc, patch = full['per_situation'], policy_report.pct, d['patch']
    assert patch['cells'] >= 1
    assert patch['avoidable'] == sum(cand.patch_avoidable(x['right'], 5, patch['cells']) for x in held)
    for flag, x in (('dreflex', d), ('patch', patch)):
        ks = [p for p in per if p[flag]]
        assert len(ks) == x['avoidable']
        assert x['right_pct'] == pc(sum(p['right'] for p in ks), len(ks))
        assert x['best_of_pct'] == pc(sum(p['learned'] for p in ks), len(ks))
    assert patch['cells'] > 2 or all(p['patch'] for p in per if p['dreflex'])     # a 3 x 3 window holds a 2 x 2
    assert json.load(open(out / 'reflex.joblib.json'))['meta']['situations'] == 6
    assert json.load(open(out / 'pub' / 'policy-train6-test1000.json')) == full          # named by configuration
    assert json.load(open(out / 'pub' / 'model-train6.json'))['meta']['situations'] == 6
    # A second run resumes: no new training episode, the held-out grids read from their cache.
    r2 = subprocess.run(cmd, env=ros_test_env(), capture_output=True, text=True, timeout=600,
                        stdin=subprocess.DEVNULL)
    assert r2.returncode == 0 and r2.stdout.count('(0 run now') == 2
    assert json.loads(r2.stdout.strip().splitlines()[-1]) == line


def test_a_new_folder_restores_training_and_grids_from_the_store(tmp_path):
    def run(out):
        cmd = [sys.executable, SCRIPT, '--analytic', '--out', str(out), '--train-situations', '4', '--chunk', '2',
               '--evals-per-task', '20', '--test-situations', '3', '--grid', '4', '--both-grid', '2', '--curve',
               '1', '--jobs', '1', '--estimator', 'hgb', '--store', str(tmp_path / 'store')]
        r = subprocess.run(cmd, env=ros_test_env(), capture_output=True, text=True, timeout=600,
                           stdin=subprocess.DEVNULL)
        assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
        return r.stdout, json.load(open(out / 'policy.json'))
    first, row = run(tmp_path / 'a')
    assert 'restored from the store' not in first and first.count('(0 run now') == 0
    stored = sorted(os.listdir(next((tmp_path / 'store').glob('c*')) / 'train'))
    assert len(stored) == 2 and sorted(os.listdir(tmp_path / 'a' / 'train')) == stored
    again, row2 = run(tmp_path / 'b')            # another machine: nothing is simulated again
    assert again.count('restored from the store') == 2 and again.count('(0 run now') == 2
    for k in ('train_episodes', 'avoidable', 'avoided_pct_of_avoidable', 'random_pct', 'frequent_pct',
              'per_situation'):
        assert row2[k] == row[k]


def test_a_killed_run_leaves_no_worker_behind(tmp_path):
    # An orphaned pool worker goes on with its training experiment (minutes here) and writes its log beside
    # the restarted run's: the workers must die with the benchmark, even SIGKILLed.
    cmd = [sys.executable, SCRIPT, '--analytic', '--out', str(tmp_path / 'policy'), '--train-situations', '20',
           '--chunk', '10', '--evals-per-task', '1000', '--test-situations', '2', '--jobs', '2']
    run = subprocess.Popen(cmd, env=ros_test_env(), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                           stdin=subprocess.DEVNULL)
    assert_workers_die_with(run, str(tmp_path / 'policy' / 'train' / '*' / 'evaluations.jsonl'))


def test_the_paired_comparison_counts_the_situations_one_contact_saves_alone():
    u = policy_report.uncertainty([True, True, False, True, True], [False, True, False, False, False])
    assert (u['learned_only'], u['frequent_only']) == (3, 0)
    assert u['paired_p'] == 0.25                                  # 3 of 3 one way: 2 * 0.5^3
    lo, hi = u['best_of_ci95']
    assert lo < 80.0 < hi and hi <= 100.0
    assert policy_report.uncertainty([], [])['best_of_ci95'] is None


def test_a_model_chosen_on_validation_grids(tmp_path):
    out = tmp_path / 'policy'
    cmd = [sys.executable, SCRIPT, '--analytic', '--out', str(out), '--train-situations', '4', '--chunk', '4',
           '--evals-per-task', '30', '--test-situations', '3', '--grid', '5', '--both-grid', '3', '--curve', '1',
           '--jobs', '1', '--validate', '2000:2', '2001:1', '--seeds', '3', '--publish', str(out / 'pub')]
    r = subprocess.run(cmd, env=ros_test_env(), capture_output=True, text=True, timeout=600, stdin=subprocess.DEVNULL)
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    full = json.load(open(out / 'pub' / 'policy-train4-val2000+2001-test1000.json'))
    assert full['grid_validation'] == {'sets': [[2000, 2], [2001, 1]], 'situations': 3, 'episodes': 3 * (25 + 81)}
    assert full['training_cost_episodes'] == full['train_episodes'] + 3 * (25 + 81) == 240 + 318
    assert set(full['selected_by'].values()) <= {'grid validation', 'grouped cross-validation'}
    assert full['hand_rule'] in ('probability', 'right', 'both') and list(full['hand_rules']) == ['4']
    assert 'model chosen on 3 validation situations' in r.stdout
    assert 'validation situation 2001/0' in r.stdout and 'held-out situation 1000/2' in r.stdout
    assert len(list(out.glob('test/*/s2000-1-g5-b3.json'))) == 1       # cached like the held-out grids
    # Classifier seeds 0-2 of the full-size model: seed 0 is the reported figure; each share recounts.
    spread, per = full['seed_spread'], full['per_situation']
    assert spread['seeds'] == 3 and len(spread['choices']) == 3 and all('hand_rule' in c for c in spread['choices'])
    assert spread['best_of'][0] == full['avoided_pct_of_avoidable']['best_of']
    assert all(len(p['learned_by_seed']) == 3 and p['learned_by_seed'][0] == p['learned'] for p in per)
    for k in range(3):
        assert spread['best_of'][k] == policy_report.pct(sum(p['learned_by_seed'][k] for p in per), full['avoidable'])
    assert spread['min'] <= spread['median'] <= spread['max']
    assert 'over 3 classifier seeds (best of)' in r.stdout


def test_dense_grid_training_with_a_smoothed_seed_ensemble(tmp_path):
    out = tmp_path / 'policy'
    cmd = [sys.executable, SCRIPT, '--analytic', '--out', str(out), '--train-situations', '3', '--chunk', '3',
           '--evals-per-task', '30', '--test-situations', '3', '--grid', '5', '--both-grid', '3', '--curve', '2',
           '--jobs', '1', '--train-grids', '2100:2', '--estimator', 'hgb', '--view', 'command', '--ensemble', '2',
           '--smooth', '0.1', '0.2', '--candidates', 'grid', '--seeds', '2', '--hand-rule', 'right',
           '--publish', str(out / 'pub')]
    r = subprocess.run(cmd, env=ros_test_env(), capture_output=True, text=True, timeout=600, stdin=subprocess.DEVNULL)
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    full = json.load(open(out / 'pub' / 'policy-train5-grids2100-ens2-smooth0.1+0.2-rightfirst-test1000.json'))
    grid_episodes = 2 * (25 + 81)                   # every grid contact of the two dense situations is a row
    assert full['grid_training'] == {'sets': [[2100, 2]], 'situations': 2, 'episodes': grid_episodes}
    assert full['train_episodes'] == 180 + grid_episodes == full['training_cost_episodes']
    assert full['recipe'] == {'view': 'command', 'estimator': 'hgb', 'ensemble': 2,
                              'smoothing': {'right': 0.1, 'both': 0.2}, 'candidates': 'grid', 'hand_rule': 'right'}
    # The forced hand rule: every model offers the right hand's contact, so best_of is the right hand's figure.
    assert full['hand_rule'] == 'right' and set(full['hand_rules'].values()) == {'right'}
    assert full['avoided_pct_of_avoidable']['best_of'] == full['avoided_pct_of_avoidable']['right']
    # Groups are sorted by seed: the archive situations (seed 100) come first, the dense ones last.
    assert [(c['train_situations'], c['grid_situations']) for c in full['learning_curve']] == [(2, 0), (5, 2)]
    assert full['learning_curve'][-1]['train_rows'] == 180 + grid_episodes
    assert [c['train_episodes'] for c in full['learning_curve']] == [
        sum(1 for row in read_logs(out) if row['situation'] < 2), 180 + grid_episodes]
    assert 'grid training situation 2100/1' in r.stdout and 'of which 2 situations on the grids' in r.stdout
    # The policy chooses on the grids: the only held-out episodes off them are the frequent contacts'.
    assert full['test_episodes'] <= 3 * (25 + 81) + 2 * 3


def read_logs(out):
    """Return the evaluation log rows of the training experiments under ``out``, each with its situation seed."""
    rows = []
    for p in sorted(glob.glob(str(out / 'train' / 'mtmb-ss*' / 'evaluations.jsonl'))):
        seed = int(os.path.basename(os.path.dirname(p)).split('-')[1][2:])      # mtmb-ss<seed>-n...
        rows += [dict(json.loads(x), situation_seed=seed) for x in open(p) if x.strip()]
    return rows


def test_curve_points_at_training_episode_budgets(tmp_path):
    out = tmp_path / 'policy'
    cmd = [sys.executable, SCRIPT, '--analytic', '--out', str(out), '--train-situations', '4', '--chunk', '2',
           '--evals-per-task', '20', '--test-situations', '2', '--grid', '4', '--both-grid', '2', '--jobs', '1',
           '--train-grids', '2100:1', '--estimator', 'hgb', '--curve-episodes', '500', '1', '150', '80', '192']
    r = subprocess.run(cmd, env=ros_test_env(), capture_output=True, text=True, timeout=600, stdin=subprocess.DEVNULL)
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    full = json.load(open(out / 'policy.json'))
    # The situations in group order (seed, id): the archives' (seeds 100, 101), then the dense one (16 + 16).
    rows = read_logs(out)
    assert len(rows) == 160 and not any(row.get('worker') == 'reused' for row in rows)
    per = {}
    for row in rows:
        key = (row['situation_seed'], row['situation'])
        per[key] = per.get(key, 0) + 1
    assert sorted(per) == [(100, 0), (100, 1), (101, 0), (101, 1)]
    episodes = [per[k] for k in sorted(per)] + [16 + 16]
    cum = [sum(episodes[:n]) for n in range(1, 6)]
    assert cum[1] == 80 and cum[-1] == 192            # a chunk's budget is 2 situations x 2 hand sets x 20

    def prefix(b):                                      # the longest prefix within the budget
        return max(n for n in range(1, 6) if cum[n - 1] <= b)
    want = [{'budget': b, 'train_situations': prefix(b), 'train_episodes': cum[prefix(b) - 1],
             'budget_reached': b <= 192} for b in (80, 150, 192, 500)]
    curve = full['learning_curve']
    assert [{k: c[k] for k in want[0]} for c in curve] == want
    assert [c['grid_situations'] for c in curve] == [0, 0, 1, 1] and want[-1]['budget_reached'] is False
    assert full['learning_curve_by']['budgets'] == [500, 1, 150, 80, 192]
    assert full['learning_curve_by']['budgets_below_one_situation'] == [1]
    assert full['learning_curve_by']['shares'] is None and 'validation' in full['learning_curve_by']['counts']
    assert 'no learning-curve point at 1 episodes' in r.stdout and 'budget 500 not reached' in r.stdout
    # The headline is still the model of all the training situations; the top-level count is unchanged.
    assert full['train_situations'] == 5 and full['train_episodes'] == 192 == full['training_cost_episodes']
    assert full['avoided_pct_of_avoidable'] == {k: curve[-1][k] for k in ('right', 'both', 'best_of')}
    assert sorted(full['hand_rules'], key=int) == sorted({str(c['train_situations']) for c in curve}, key=int)


def test_validation_seeds_are_checked(capsys):
    assert parse_policy(['--validate', '1500:20', '1501:14']).validate == [(1500, 20), (1501, 14)]
    for bad, says in ((['1500'], 'takes SEED:N pairs'), (['a:2'], 'takes SEED:N pairs'),
                      (['1000:5'], '--validate 1000:5: N >= 1, and the seed neither'), (['101:5'], '--validate 101:5'),
                      (['1500:0'], '--validate 1500:0')):
        with pytest.raises(SystemExit):
            parse_policy(['--validate'] + bad)
        assert says in capsys.readouterr().err
    with pytest.raises(SystemExit):
        parse_policy(['--seeds', '0'])
    assert '--jobs, --seeds, --ensemble >= 1 are required' in capsys.readouterr().err
    assert parse_policy(['--train-grids', '1500:3', '--validate', '1501:2']).train_grids == [(1500, 3)]
    for argv, says in ((['--train-grids', '1000:5'], '--train-grids 1000:5: N >= 1'),
                       (['--train-grids', '1500:2', '--validate', '1500:2'], '--validate 1500:2'),
                       (['--train-grids', 'x'], '--train-grids takes SEED:N pairs'),
                       (['--smooth', '0.1', '-1'], '--smooth takes two sigmas'),
                       (['--ensemble', '0'], '--seeds, --ensemble >= 1 are required'),
                       (['--train-situations', '0'], 'no training data')):
        with pytest.raises(SystemExit):
            parse_policy(argv)
        assert says in capsys.readouterr().err
