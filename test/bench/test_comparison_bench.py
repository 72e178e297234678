"""bench/comparison.py as a process: its pool workers die with it (the campaign itself: test_campaign.py)."""

import os
import subprocess
import sys

from proc_tools import assert_workers_die_with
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
    assert_workers_die_with(run, str(out / 'none' / '*' / 'evaluations.jsonl'))
