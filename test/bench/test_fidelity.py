"""bench/fidelity.py end to end on one small Talos situation: a JSON line per rule set, and a resumed run."""

import json
import os
import subprocess
import sys

from ros_session import test_env as ros_test_env

SCRIPT = os.path.join(os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))), 'bench',
                      'fidelity.py')


def _lines(stdout):
    return [json.loads(line) for line in stdout.splitlines() if line.startswith('{')]


def test_fidelity_reports_every_rule_set_and_resumes_from_its_folder(tmp_path):
    cmd = [sys.executable, SCRIPT, '--situations', '1', '--grid', '2', '--both-situations', '1', '--both-grid', '2',
           '--jobs', '1', '--out', str(tmp_path / 'fid')]
    r = subprocess.run(cmd, env=ros_test_env(), capture_output=True, text=True, timeout=600, stdin=subprocess.DEVNULL)
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    rows = _lines(r.stdout)
    assert [row['rules'] for row in rows] == ['arm_spheres', 'model_spheres', 'none', 'robot_meshes']
    assert [row['default'] for row in rows] == [False, False, True, False]   # the configuration's rule set
    assert all(row['episodes'] == 4 + 16 and row['resumed_situations'] == 0 for row in rows)
    assert sum(rows[2]['statuses'].values()) == 20                          # none: no situation left out
    assert len(os.listdir(tmp_path / 'fid')) == 1
    # The same arguments again: the situation is read back, the figures are the same.
    r2 = subprocess.run(cmd, env=ros_test_env(), capture_output=True, text=True, timeout=600,
                        stdin=subprocess.DEVNULL)
    assert r2.returncode == 0 and '1 situations taken from' in r2.stdout
    again = _lines(r2.stdout)
    strip = ('minutes', 'resumed_situations')
    assert [{k: v for k, v in row.items() if k not in strip} for row in again] == \
        [{k: v for k, v in row.items() if k not in strip} for row in rows]
    assert all(row['resumed_situations'] == 1 for row in again)


def test_the_resume_key_is_every_argument_but_jobs_name_and_out():
    sys.path.insert(0, os.path.dirname(SCRIPT))
    try:
        import fidelity
    finally:
        sys.path.pop(0)
    import argparse

    def key(**kw):
        base = dict(situations=20, grid=21, both_situations=10, both_grid=4, seed=0, jobs=2, config=None, set=None,
                    name='', out='a')
        return fidelity._run_key(argparse.Namespace(**dict(base, **kw)))
    assert key() == key(jobs=1, name='label', out='b')
    assert len({key(), key(grid=5), key(seed=1), key(set='{controller: {hand_kp: 31.0}}'), key(situations=10)}) == 5
