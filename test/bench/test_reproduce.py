"""bench/reproduce.py end to end on analytic workers: every experiment, the table, the plot, the dataset."""

import json
import os
import subprocess
import sys

from ros_session import test_env as ros_test_env

SCRIPT = os.path.join(os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))), 'bench',
                      'reproduce.py')


def test_reproduce_pipeline_on_the_analytic_family(tmp_path):
    out = tmp_path / 'cmp'
    cmd = [sys.executable, SCRIPT, '--analytic', '--replications', '2', '--out', str(out)]
    r = subprocess.run(cmd, env=ros_test_env(), capture_output=True, text=True, timeout=240, stdin=subprocess.DEVNULL)
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    cmp = json.load(open(out / 'comparison.json'))
    assert set(cmp['algorithms']) == {'mtmb', 'random', 'grid', 'taskwise'}
    assert all(a['replications'] == 2 for a in cmp['algorithms'].values())
    table = (out / 'comparison.md').read_text()
    assert '| MTMB-MAP-Elites |' in table and '67.8 +- 3.7' in table and 'Extrapolated full protocol' in table
    assert (out / 'comparison.png').stat().st_size > 10000 and (out / 'dataset.npz').exists()
    assert sorted(p for p in os.listdir(out) if p.startswith('mtmb-r')) == ['mtmb-r0', 'mtmb-r1']
    # A second run finds everything done and only rewrites the report.
    r2 = subprocess.run(cmd, env=ros_test_env(), capture_output=True, text=True, timeout=240, stdin=subprocess.DEVNULL)
    assert r2.returncode == 0 and r2.stdout.count('done already') == 8
