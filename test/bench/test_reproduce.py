"""bench/reproduce.py end to end on analytic workers: every experiment, the table, the plot, the dataset."""

import gzip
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
    for a in cmp['algorithms'].values():
        assert len(a['tasks_solved_pct']) == 2 and len(a['solutions_per_solved_task']) == 2
        assert a['statistics']['tasks_solved_pct']['n'] == 2
    assert a['folders'] == ['taskwise-r0', 'taskwise-r1']
    assert cmp['replications'] == 2 and cmp['budget'] == cmp['tasks'] * cmp['evaluations_per_task']
    assert set(cmp['tests']['tasks_solved_pct']) == {'random', 'grid', 'taskwise'}
    assert cmp['tests']['tasks_solved_pct']['grid']['smallest_p'] == 2 / 6   # C(4, 2) = 6 splits
    assert cmp['commit'] and cmp['default_rules'] == 'none' and cmp['episode_cost_s'] > 0 and cmp['minutes'] > 0
    table = (out / 'comparison.md').read_text()
    assert '| MTMB-MAP-Elites | 2 |' in table and '67.8 +- 3.7' in table and 'Extrapolated full protocol' in table
    assert 'no difference can be significant' in table
    assert (out / 'comparison.png').stat().st_size > 10000 and (out / 'dataset.npz').exists()
    assert sorted(p for p in os.listdir(out) if p.startswith('mtmb-r')) == ['mtmb-r0', 'mtmb-r1']
    # A second run finds everything done and only rewrites the report.
    r2 = subprocess.run(cmd, env=ros_test_env(), capture_output=True, text=True, timeout=240, stdin=subprocess.DEVNULL)
    assert r2.returncode == 0 and r2.stdout.count('done already') == 8
    assert len(json.load(open(out / 'provenance.json'))['runs']) == 2
    # Report and publish without nodes: the small outputs, each experiment's summary and gzipped log.
    pub = tmp_path / 'published'
    r3 = subprocess.run([sys.executable, SCRIPT, '--analytic', '--replications', '2', '--out', str(out),
                         '--report-only', '--publish', str(pub)], env=ros_test_env(), capture_output=True,
                        text=True, timeout=120, stdin=subprocess.DEVNULL)
    assert r3.returncode == 0, r3.stdout[-3000:] + r3.stderr[-3000:]
    assert {'comparison.json', 'comparison.md', 'comparison.png', 'provenance.json'} <= set(os.listdir(pub))
    with gzip.open(pub / 'grid-r1' / 'evaluations.jsonl.gz', 'rt') as f:
        assert f.read() == (out / 'grid-r1' / 'evaluations.jsonl').read_text()
    assert json.load(open(pub / 'grid-r1' / 'summary.json'))['state'] == 'done'
    # Asking for a replication that is not there is refused, not reported.
    r4 = subprocess.run([sys.executable, SCRIPT, '--analytic', '--replications', '3', '--out', str(out),
                         '--report-only'], env=ros_test_env(), capture_output=True, text=True, timeout=120,
                        stdin=subprocess.DEVNULL)
    assert r4.returncode == 1 and 'not done yet: mtmb-r2' in r4.stdout


def test_the_stability_check_reruns_all_solutions_or_a_seeded_sample():
    from mtmb_ros.studies.comparison import reproduction as mod
    keys = {(s, 'right', (0.1 * k, 1.0)) for s in range(4) for k in range(25)}
    assert mod.choose_solutions(keys, 0) == sorted(keys) == mod.choose_solutions(keys, 500)
    sample = mod.choose_solutions(keys, 30)
    assert len(set(sample)) == 30 and set(sample) <= keys and sample == sorted(sample)
    assert mod.choose_solutions(set(keys), 30) == sample          # the same on every resume
    assert mod.choose_solutions(keys, 30, seed=1) != sample
