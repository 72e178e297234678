"""bench/policy.py end to end on the analytic family: training runs, held-out grids, the table, the JSON line."""

import json
import os
import subprocess
import sys

from ros_session import test_env as ros_test_env

SCRIPT = os.path.join(os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))), 'bench',
                      'policy.py')
KEYS = {'bench', 'train_situations', 'train_episodes', 'test_situations', 'avoidable', 'avoided_pct_of_avoidable',
        'random_pct', 'frequent_pct'}


def test_policy_pipeline_on_the_analytic_family(tmp_path):
    out = tmp_path / 'policy'
    cmd = [sys.executable, SCRIPT, '--analytic', '--out', str(out), '--train-situations', '6', '--chunk', '3',
           '--evals-per-task', '30', '--test-situations', '5', '--grid', '5', '--both-grid', '3', '--curve', '2',
           '--jobs', '1', '--estimator', 'hgb', '--save-model', str(out / 'reflex.joblib')]
    r = subprocess.run(cmd, env=ros_test_env(), capture_output=True, text=True, timeout=600, stdin=subprocess.DEVNULL)
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    line = json.loads(r.stdout.strip().splitlines()[-1])
    assert set(line) == KEYS and line['bench'] == 'policy'
    assert line['train_situations'] == 6 and line['train_episodes'] == 360 and line['test_situations'] == 5
    assert set(line['avoided_pct_of_avoidable']) == {'right', 'both', 'best_of'}
    full = json.load(open(out / 'policy.json'))
    assert [c['train_situations'] for c in full['learning_curve']] == [3, 6] and full['family'] == 'analytic'
    assert full['test_episodes'] >= 5 * (25 + 81) and 'learned reflex' in r.stdout
    assert json.load(open(out / 'reflex.joblib.json'))['meta']['situations'] == 6
    # A second run resumes: no new training episode, the held-out grids read from their cache.
    r2 = subprocess.run(cmd, env=ros_test_env(), capture_output=True, text=True, timeout=600,
                        stdin=subprocess.DEVNULL)
    assert r2.returncode == 0 and r2.stdout.count('(0 run now') == 2
    assert json.loads(r2.stdout.strip().splitlines()[-1]) == line
