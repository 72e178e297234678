"""``mtmb demo`` on analytic workers: the whole path (launcher, optimizer, experiment, summary), and Ctrl-C."""

import glob
import json
import os
import signal
import subprocess
import sys
import time

from ros_session import popen, run_mtmb, session_processes, test_env as ros_test_env


def demo_config(tmp_path, budget, delay):
    cfg = {
        'launch': {'workers': 2, 'timeout': 60, 'nodes': [
            {'executable': 'optimizer_node'},
            {'executable': 'analytic_worker', 'per_worker': True, 'parameters': {'delay': delay}}]},
        'experiment': {'family': 'analytic', 'situations': 4, 'budget': budget,
                       'results_root': str(tmp_path / 'results')},
    }
    path = tmp_path / 'demo.yaml'
    path.write_text(json.dumps(cfg))
    return str(path)


def test_demo_runs_an_experiment_and_prints_its_summary(tmp_path):
    r = run_mtmb('demo', '--config', demo_config(tmp_path, 200, 0.001), '--log-dir', tmp_path / 'log',
                 timeout=180, check=0)
    assert '$ mtmb node list' in r.stdout and '/worker_1/analytic_worker' in r.stdout
    # Every node of the plan is listed (the listing waits for them), and the services are the project's own.
    nodes = r.stdout.split('$ mtmb node list')[1].split('$ mtmb topic list')[0].split()
    assert {'/optimizer_node', '/worker_0/analytic_worker', '/worker_1/analytic_worker'} <= set(nodes)
    services = r.stdout.split('$ mtmb service list')[1].split('$ mtmb experiment start')[0]
    assert '/start_experiment [mtmb_interfaces/srv/StartExperiment]' in services
    assert 'parameters' not in services and 'type_description' not in services
    assert 'done: 200 evaluations' in r.stdout and 'sol/solved' in r.stdout
    (folder,) = glob.glob(str(tmp_path / 'results' / 'mtmb-s0-*'))
    assert json.load(open(os.path.join(folder, 'summary.json')))['evaluations'] == 200
    assert os.path.exists(os.path.join(folder, 'plots', 'progress.png'))


def test_ctrl_c_stops_the_demo_mid_experiment_and_keeps_a_resumable_folder(tmp_path):
    exe = os.path.join(os.path.dirname(sys.executable), 'mtmb')
    proc = popen([exe, 'demo', '--config', demo_config(tmp_path, 100000, 0.01), '--log-dir',
                  str(tmp_path / 'log')], env=ros_test_env(), stdout=subprocess.PIPE,
                 stderr=subprocess.STDOUT, text=True, start_new_session=True)
    try:
        end = time.monotonic() + 90
        while not glob.glob(str(tmp_path / 'results' / 'mtmb-s0-*' / 'evaluations.jsonl')):
            assert time.monotonic() < end and proc.poll() is None
            time.sleep(0.2)
        time.sleep(1.0)
        os.killpg(proc.pid, signal.SIGINT)
        out, _ = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
    assert 'SIGINT received: stopping the nodes' in out
    (folder,) = glob.glob(str(tmp_path / 'results' / 'mtmb-s0-*'))
    summary = json.load(open(os.path.join(folder, 'summary.json')))
    with open(os.path.join(folder, 'evaluations.jsonl')) as f:
        n = sum(1 for _ in f)
    assert summary['state'] == 'stopped' and 0 < summary['evaluations'] == n < 100000
    time.sleep(1.0)
    assert not [p for p in session_processes() if p != proc.pid]
