"""bench/comparison.py as a process: its pool workers die with it (the campaign itself: test_campaign.py)."""

import glob
import os
import signal
import subprocess
import sys
import time

from proc_tools import alive, children
from ros_session import test_env as ros_test_env
import yaml

SCRIPT = os.path.join(os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))), 'bench',
                      'comparison.py')


def test_a_killed_campaign_leaves_no_worker_behind(tmp_path):
    # An orphaned pool worker goes on with its experiment and appends to its log while a resumed campaign
    # writes the same log: the workers must die with the bench, even SIGKILLed. Two long analytic experiments.
    config = {'experiment': {'situations': 3, 'budget': 10 ** 6, 'family': 'analytic', 'checkpoint_every': 1000},
              'compare': {'algorithms': ['mtmb', 'random'], 'replications': 1, 'rule_sets': ['none']}}
    path = tmp_path / 'campaign.yaml'
    path.write_text(yaml.safe_dump(config))
    out = tmp_path / 'out'
    run = subprocess.Popen([sys.executable, SCRIPT, '--config', str(path), '--out', str(out), '--jobs', '2'],
                           env=ros_test_env(), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                           stdin=subprocess.DEVNULL)
    workers = []
    logs = str(out / 'none' / '*' / 'evaluations.jsonl')
    try:
        deadline = time.monotonic() + 120

        def started():
            found = glob.glob(logs)
            return len(found) == 2 and all(os.path.getsize(p) for p in found)
        while time.monotonic() < deadline and not started():
            time.sleep(0.05)
        workers = [w for w in children(run.pid) if alive(w)]
        assert started() and run.poll() is None        # both workers are in their experiments
        run.send_signal(signal.SIGKILL)
        run.wait(10)
        deadline = time.monotonic() + 5
        while any(alive(w) for w in workers) and time.monotonic() < deadline:
            time.sleep(0.05)
        assert workers and not any(alive(w) for w in workers)
        sizes = [os.path.getsize(p) for p in glob.glob(logs)]
        time.sleep(0.5)
        assert [os.path.getsize(p) for p in glob.glob(logs)] == sizes      # nobody writes the logs any more
    finally:
        for pid in [run.pid] + workers:
            if alive(pid):
                os.kill(pid, signal.SIGKILL)
