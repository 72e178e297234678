"""``mtmb up`` under faults: a killed worker and a killed optimizer are restarted, the experiment loses nothing."""

import json
import os
import re
import signal
import subprocess
import sys
import time

from ros_session import popen, run_mtmb, stop_process_group, TEST_DOMAIN, test_env as ros_test_env

from mtmb_ros import ros_env


def read_until(proc, pattern, lines, timeout=60.0):
    """Append output lines to ``lines`` up to the first that matches; return its match."""
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        line = proc.stdout.readline()
        if not line:
            break
        lines.append(line.rstrip('\n'))
        m = re.search(pattern, line)
        if m:
            return m
    raise AssertionError(f'{pattern!r} not seen; output: {lines[-30:]}')


def rows(folder):
    path = os.path.join(folder, 'evaluations.jsonl')
    if not os.path.exists(path):
        return []
    with open(path) as f:
        return [json.loads(line) for line in f if line.endswith('\n')]


def wait_rows(folder, n, timeout=90.0):
    end = time.monotonic() + timeout
    while len(rows(folder)) < n:
        assert time.monotonic() < end, f'{len(rows(folder))} evaluations after {timeout} s'
        time.sleep(0.1)


def wait_done(folder, timeout=120.0):
    end = time.monotonic() + timeout
    path = os.path.join(folder, 'summary.json')
    while True:
        if os.path.exists(path):
            with open(path) as f:
                if json.load(f).get('state') == 'done':
                    return
        assert time.monotonic() < end, f'not done after {timeout} s'
        time.sleep(0.2)


def other_domain():
    """Return a domain of no test session of this run: half the range away from this one's."""
    free = [d for d in range(1, ros_env.TEST_DOMAIN_SPAN + 1) if d != ros_env.PROJECT_DOMAIN_ID]
    return free[(free.index(TEST_DOMAIN) + len(free) // 2) % len(free)]


def test_killed_worker_and_optimizer_are_restarted_and_nothing_is_lost_or_repeated(tmp_path):
    cfg = {'launch': {'workers': 2, 'timeout': 60, 'restarts': 3, 'restart_delay': 0.2, 'nodes': [
        {'executable': 'optimizer_node', 'parameters': {'workers': ['/worker_0', '/worker_1']}},
        {'executable': 'analytic_worker', 'per_worker': True, 'parameters': {'delay': 0.01}}]},
        'experiment': {'family': 'analytic', 'situations': 4, 'results_root': str(tmp_path / 'results')}}
    path = tmp_path / 'up.yaml'
    path.write_text(json.dumps(cfg))
    exe = os.path.join(os.path.dirname(sys.executable), 'mtmb')
    proc = popen([exe, 'up', '--config', str(path), '--log-dir', str(tmp_path / 'logs')],
                 env=ros_test_env(), stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                 start_new_session=True)
    lines = []
    try:
        read_until(proc, r'all 3 node\(s\) are up', lines)
        pids = {m.group(1): int(m.group(2)) for line in lines
                for m in [re.search(r'started (\S+) \(pid (\d+)\)', line)] if m}
        folder = str(tmp_path / 'results' / 'run')
        budget = 2400
        run_mtmb('experiment', 'start', '--algorithm', 'mtmb', '--budget', budget, '--seed', 4,
                 '--results-dir', folder, timeout=60, check=0)
        # Another launch on another domain shares the results root and shuts down cleanly: it must not remove
        # the marker of the first launch's experiment (nor resume it).
        other = tmp_path / 'other.yaml'
        other.write_text(json.dumps({'launch': {'timeout': 60, 'nodes': [{'executable': 'optimizer_node'}]},
                                     'experiment': {'family': 'analytic', 'results_root': str(tmp_path / 'results')}}))
        env = dict(ros_test_env(), ROS_DOMAIN_ID=str(other_domain()))
        second = popen([exe, 'up', '--config', str(other), '--log-dir', str(tmp_path / 'logs2'), '--duration', '2'],
                       env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        try:
            wait_rows(folder, 150)
            os.killpg(pids['/worker_0/analytic_worker'], signal.SIGKILL)
            read_until(proc, r'restarted /worker_0/analytic_worker', lines)
            out, _ = second.communicate(timeout=90)
        finally:
            if second.poll() is None:
                stop_process_group(second)
        assert second.returncode == 0 and 'stopped 1 node(s)' in out, out
        assert f'ROS_DOMAIN_ID={other_domain()} ' in out
        assert len(rows(folder)) < budget - 500
        os.killpg(pids['/optimizer_node'], signal.SIGKILL)
        read_until(proc, r'restarted /optimizer_node', lines)
        n = len(rows(folder))
        assert n < budget
        # The restarted optimizer resumes the experiment it held, with no request.
        wait_done(folder)
        log = rows(folder)
        assert len(log) == budget and sorted(x['ask'] for x in log) == list(range(budget))
        assert [x['n'] for x in log] == list(range(1, budget + 1))
        assert {x['worker'] for x in log[n:]} == {'/worker_0', '/worker_1'}     # the restarted worker rejoined
        assert proc.poll() is None
        proc.send_signal(signal.SIGINT)
        rest, _ = proc.communicate(timeout=30)
        assert proc.returncode == 0, rest
    finally:
        if proc.poll() is None:
            stop_process_group(proc)
