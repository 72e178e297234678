"""``mtmb up`` / ``mtmb run``: the node plan, and real runs with fixture nodes (waiting, SIGINT, a death)."""

import os
import re
import signal
import subprocess
import sys
import time

import pytest
from ros_session import alive, FIXTURE_NODE, mtmb_inproc, popen, stop_process_group, TEST_DOMAIN, wait_for_node
from ros_session import test_env as ros_test_env
import yaml

from mtmb_ros.cli import launch_plan, supervisor
from mtmb_ros.cli.ros_tools import CliError

REGISTRY = {'optimizer_node': 'mtmb_ros.nodes.optimizer_node:main', 'sim_node': 'mtmb_ros.nodes.sim_node:main',
            'wbc_node': 'mtmb_ros.nodes.wbc_node:main'}


def test_default_plan_puts_worker_nodes_in_worker_namespaces():
    specs, skipped = launch_plan.plan_nodes({}, workers=2, registry=REGISTRY)
    assert [s.label for s in specs] == ['/optimizer_node', '/worker_0/sim_node', '/worker_1/sim_node',
                                        '/worker_0/wbc_node', '/worker_1/wbc_node']
    assert skipped == []
    with_worker = dict(REGISTRY, worker='mtmb_ros.nodes.worker:main')
    specs, _ = launch_plan.plan_nodes({}, workers=1, registry=with_worker)
    assert [s.label for s in specs] == ['/optimizer_node', '/worker_0/worker']
    # The helpers that need more than a config are started by hand: the analytic worker, the reflex node.
    helpers = dict(with_worker, analytic_worker='mtmb_ros.nodes.analytic_worker:main',
                   reflex_node='mtmb_ros.nodes.reflex_node:main')
    specs, _ = launch_plan.plan_nodes({}, workers=1, registry=helpers)
    assert [s.label for s in specs] == ['/optimizer_node', '/worker_0/worker']


def test_config_plan_params_and_skipped_nodes():
    config = {'launch': {'workers': 3, 'nodes': [
        {'executable': 'sim_node', 'per_worker': True, 'parameters': {'rate': 100.0, 'name': 'x'}},
        {'executable': 'not_yet_written'},
        {'executable': 'probe', 'cmd': ['python3', 'probe.py'], 'nodes': ['a', 'b'], 'namespace': 'ns'}]}}
    specs, skipped = launch_plan.plan_nodes(config, registry=REGISTRY)
    assert skipped == ['not_yet_written']
    assert [s.namespace for s in specs] == ['/worker_0', '/worker_1', '/worker_2', '/ns']
    argv = specs[0].argv(REGISTRY)
    assert argv[:2] == [sys.executable, '-c'] and 'from mtmb_ros.nodes.sim_node import main' in argv[2]
    assert argv[3:] == ['--ros-args', '-r', '__ns:=/worker_0', '-p', 'rate:=100.0', '-p', 'name:=x']
    assert specs[3].argv() == ['python3', 'probe.py', '--ros-args', '-r', '__ns:=/ns']
    assert specs[3].expected() == ['/ns/a', '/ns/b']


@pytest.mark.parametrize('config, message', [
    ({'launch': {'nodes': [{'exe': 'x'}]}}, 'bad launch entry'),
    ({'launch': {'nodes': [{'executable': 'sim_node', 'bogus': 1}]}}, 'bad launch entry'),
    ({'launch': {'workers': 0}}, 'positive integer'),
])
def test_bad_plans(config, message):
    with pytest.raises(CliError, match=message):
        launch_plan.plan_nodes(config, registry=REGISTRY)


def test_run_unknown_node_lists_the_known_ones(capsys):
    code, _ = mtmb_inproc('run', 'no_such_node')
    err = capsys.readouterr().err
    assert code == 1 and "unknown node 'no_such_node'" in err
    known = launch_plan.node_registry.discover()
    assert (f"known nodes: {', '.join(known)}" in err) if known else ('has no nodes yet' in err)


def test_missing_setup_says_what_to_run(monkeypatch, capsys):
    import importlib.util
    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, 'find_spec', lambda name, *a: None if name == 'rclpy' else real(name, *a))
    assert mtmb_inproc('node', 'list')[0] == 2
    assert 'make venv' in capsys.readouterr().err
    monkeypatch.setattr(importlib.util, 'find_spec',
                        lambda name, *a: None if name == 'mtmb_interfaces' else real(name, *a))
    assert mtmb_inproc('node', 'list')[0] == 2
    assert 'make interfaces' in capsys.readouterr().err


def fixture_entry(name, **params):
    return {'executable': name, 'cmd': [sys.executable, FIXTURE_NODE], 'name': name, 'namespace': '/up_test',
            'parameters': params}


def start_up(tmp_path, entries, extra_env=None, **launch):
    cfg = tmp_path / 'up.yaml'
    cfg.write_text(yaml.safe_dump({'launch': {'timeout': 20, 'nodes': entries, **launch}}))
    env = ros_test_env(**(extra_env or {}))
    env.pop('ROS_AUTOMATIC_DISCOVERY_RANGE')  # mtmb must default it for its children
    exe = os.path.join(os.path.dirname(sys.executable), 'mtmb')
    return popen([exe, 'up', '--config', str(cfg), '--log-dir', str(tmp_path / 'logs')], env=env,
                 stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, start_new_session=True)


def read_until(proc, pattern, timeout=30.0):
    """Return the output lines up to the first matching line (fail at EOF or timeout)."""
    lines, end = [], time.monotonic() + timeout
    while time.monotonic() < end:
        line = proc.stdout.readline()
        if not line:
            break
        lines.append(line.rstrip('\n'))
        if re.search(pattern, line):
            return lines
    raise AssertionError(f'{pattern!r} not seen; output: {lines}')


def pids_of(lines):
    return [int(m.group(1)) for line in lines for m in [re.search(r'started \S+ \(pid (\d+)\)', line)] if m]


def test_up_waits_for_nodes_and_sigint_stops_all(tmp_path):
    proc = start_up(tmp_path, [fixture_entry('slow', start_delay=1.5), fixture_entry('fast')])
    try:
        lines = read_until(proc, r'all 2 node\(s\) are up')
        pids = pids_of(lines)
        assert len(pids) == 2 and all(alive(p) for p in pids)
        assert any('/up_test/slow is up' in line for line in lines)
        assert sum('log: ' in line for line in lines) == 2
        assert os.path.isfile(tmp_path / 'logs' / 'up_test.slow.log')
        # They are on the graph now (no fixed sleep anywhere), in the project environment.
        wait_for_node('/up_test/slow', timeout=5.0)
        wait_for_node('/up_test/fast', timeout=5.0)
        for pid in pids:
            with open(f'/proc/{pid}/environ', 'rb') as f:
                env = dict(kv.split(b'=', 1) for kv in f.read().split(b'\0') if b'=' in kv)
            assert env[b'ROS_AUTOMATIC_DISCOVERY_RANGE'] == b'LOCALHOST'
            assert env[b'ROS_DOMAIN_ID'] == str(TEST_DOMAIN).encode()
        # DDS must not join the multicast discovery group on a real interface.
        if os.path.exists('/proc/net/igmp'):
            device = None
            with open('/proc/net/igmp') as f:
                for line in f:
                    if not line.startswith('\t'):
                        device = line.split()[1] if len(line.split()) > 1 else None
                    elif '0100FFEF' in line:  # 239.255.0.1
                        assert device == 'lo', f'multicast 239.255.0.1 joined on {device}'
        # A second launch of the same plan on this domain starts nothing: its nodes would answer for ours.
        (tmp_path / 'second').mkdir()
        # A long window: the check ends as soon as both names are seen, and a loaded machine may take seconds.
        second = start_up(tmp_path / 'second', [fixture_entry('slow', start_delay=1.5), fixture_entry('fast')],
                          discovery_window=30.0)
        try:
            out, _ = second.communicate(timeout=60)
        finally:
            if second.poll() is None:
                stop_process_group(second)
        assert second.returncode == 1, out
        # It names the plan's nodes: the window lets it see both.
        assert re.search(rf'node\(s\) /up_test/fast, /up_test/slow already run on ROS_DOMAIN_ID='
                         rf'{TEST_DOMAIN} ', out), out
        assert 'started' not in out
        assert all(alive(p) for p in pids)
        proc.send_signal(signal.SIGINT)
        rest, _ = proc.communicate(timeout=20)
        assert proc.returncode == 0, rest
        assert 'SIGINT received: stopping the nodes' in rest and 'stopped 2 node(s)' in rest
        assert not any(alive(p) for p in pids)
    finally:
        if proc.poll() is None:
            stop_process_group(proc)


def test_up_restarts_a_node_that_died_then_gives_up_and_stops_everything(tmp_path):
    # Not a worker: once given up, nothing can go on without it.
    proc = start_up(tmp_path, [fixture_entry('doomed', exit_after=1.0), fixture_entry('survivor')],
                    restarts=1, restart_delay=0.2, timeout=60)
    try:
        out, _ = proc.communicate(timeout=90)
    finally:
        if proc.poll() is None:
            stop_process_group(proc)
    assert proc.returncode == 1, out
    deaths = re.findall(r'node /up_test/doomed \(pid \d+\) died with exit code 3; see \S+up_test.doomed.log', out)
    assert len(deaths) == 2, out
    assert 'restarted /up_test/doomed' in out and 'giving up /up_test/doomed after 1 restart(s)' in out
    assert 'stopping the other nodes' in out
    assert not any(alive(p) for p in pids_of(out.splitlines()))


def test_up_restarts_a_dying_worker_gives_it_up_and_the_others_go_on(tmp_path):
    entry = dict(fixture_entry('doomed', exit_after=0.5), per_worker=True)
    proc = start_up(tmp_path, [entry, fixture_entry('survivor')], restarts=2, restart_delay=0.2, timeout=60)
    try:
        lines = read_until(proc, r'giving up /up_test/worker_0/doomed after 2 restart\(s\); the other nodes go on',
                           timeout=90)
        assert sum('restarted /up_test/worker_0/doomed' in line for line in lines) == 2, lines
        survivor = [p for line in lines for p in pids_of([line]) if 'survivor' in line]
        assert len(survivor) == 1 and alive(survivor[0])
        wait_for_node('/up_test/survivor', timeout=5.0)
        proc.send_signal(signal.SIGINT)
        rest, _ = proc.communicate(timeout=20)
        assert proc.returncode == 0, rest
        assert not alive(survivor[0])
    finally:
        if proc.poll() is None:
            stop_process_group(proc)


def test_restart_policy_backs_off_gives_up_and_forgets_after_a_stable_run():
    policy = supervisor.RestartPolicy(limit=3, delay=1.0, max_delay=3.0, stable=60.0)
    assert policy.next(0, started=0.0, died=5.0) == (0, 6.0)
    assert policy.next(1, started=6.0, died=7.0) == (1, 9.0)
    assert policy.next(2, started=9.0, died=10.0) == (2, 13.0)     # 4 s capped at 3
    assert policy.next(3, started=13.0, died=14.0) == (3, None)     # given up
    assert policy.next(3, started=13.0, died=100.0) == (0, 101.0)   # it ran 87 s: a fresh start
