"""The optimizer node through its real services and topics, over analytic workers (fast evaluations)."""

import json
import os
import signal
import time

import pytest
from ros_session import run_mtmb, start_node_process, stop_process_group, wait_for_node

from mtmb_interfaces.msg import ExperimentProgress, ExperimentStatus
from mtmb_interfaces.srv import GetStatus, StartExperiment, StopExperiment

WORKERS = ('/a0', '/a1')


def start_optimizer(ns, workers, root):
    """Start an optimizer whose results root is ``root`` (the tests' folders are under pytest's base temp)."""
    return start_node_process('mtmb_ros.nodes.optimizer_node', ns, '-p',
                              f'workers:=[{", ".join(repr(w) for w in workers)}]', '-p', 'progress_period:=0.2',
                              '-p', f'results_root:={root}')


@pytest.fixture(scope='module')
def results_root(tmp_path_factory):
    return str(tmp_path_factory.getbasetemp())


@pytest.fixture(scope='module')
def analytic_workers():
    procs = [start_node_process('mtmb_ros.nodes.analytic_worker', ns, '-p', 'delay:=0.003') for ns in WORKERS]
    try:
        for ns, p in zip(WORKERS, procs):
            wait_for_node(f'{ns}/analytic_worker', proc=p)
        yield procs
    finally:
        for p in procs:
            stop_process_group(p)


@pytest.fixture
def optimizer(analytic_workers, results_root, ros_client):
    """Start an optimizer in /opt that uses both analytic workers; yield a restartable handle."""
    class Handle:
        def start(self, workers=WORKERS):
            self.proc = start_optimizer('/opt', workers, results_root)
            wait_for_node('/opt/optimizer_node', proc=self.proc)
            # An optimizer killed by an earlier test stays on the graph for a while: wait for a live answer.
            wait_responsive(ros_client)
            return self.proc
    h = Handle()
    h.start()
    # An experiment of a few hundred analytic evaluations ends in about a second: a test starts it only once
    # both workers are matched, or a slow discovery leaves one of them out.
    wait_workers(ros_client, len(WORKERS))
    try:
        yield h
    finally:
        stop_process_group(h.proc)


def ready_client(ros_client, srv_type, name, timeout=20.0):
    """Return a client of ``name`` whose server is matched and settled: its requests get their answers."""
    node, ex = ros_client
    cli = node.create_client(srv_type, name)
    end = time.monotonic() + timeout
    while not cli.service_is_ready():
        if time.monotonic() >= end:
            node.destroy_client(cli)
            raise AssertionError(f'{name} not available')
        ex.spin_once(timeout_sec=0.05)
    # A request sent the instant the server is seen can lose its response (the response writer may not be
    # matched yet): let discovery settle once.
    settle = time.monotonic() + 0.3
    while time.monotonic() < settle:
        ex.spin_once(timeout_sec=0.05)
    return cli


def ask(ros_client, cli, request, timeout=20.0):
    """Send ``request`` on a ready client; return the response."""
    _, ex = ros_client
    end = time.monotonic() + timeout
    fut = cli.call_async(request)
    while not fut.done():
        assert time.monotonic() < end, f'{cli.srv_name} did not answer'
        ex.spin_once(timeout_sec=0.05)
    return fut.result()


def call(ros_client, srv_type, name, timeout=20.0, **fields):
    node, _ = ros_client
    cli = ready_client(ros_client, srv_type, name, timeout)
    try:
        return ask(ros_client, cli, srv_type.Request(**fields), timeout)
    finally:
        node.destroy_client(cli)


def wait_responsive(ros_client, timeout=30.0):
    """Call get_status until it answers: after a kill, discovery still knows the dead server for a while."""
    end = time.monotonic() + timeout
    while True:
        try:
            return call(ros_client, GetStatus, '/opt/get_status', timeout=3.0)
        except AssertionError:
            assert time.monotonic() < end, 'the optimizer never answered'


def wait_workers(ros_client, n, timeout=30.0):
    """Wait until the optimizer reports ``n`` usable workers."""
    end = time.monotonic() + timeout
    while (st := call(ros_client, GetStatus, '/opt/get_status').status).progress.workers != n:
        assert time.monotonic() < end, f'{st.progress.workers} usable worker(s), not {n}, after {timeout} s'
        time.sleep(0.1)


def analytic_yaml(root, **exp):
    return json.dumps({'experiment': {'family': 'analytic', 'results_root': str(root), 'checkpoint_every': 20,
                                      **exp}})


def wait_state(ros_client, states, timeout=60.0):
    end = time.monotonic() + timeout
    while True:
        st = call(ros_client, GetStatus, '/opt/get_status').status
        if st.state in states and 'writing' not in st.message:
            return st
        assert time.monotonic() < end, f'state {st.state} ({st.message}) after {timeout} s'
        time.sleep(0.1)


def rows(folder):
    with open(os.path.join(folder, 'evaluations.jsonl')) as f:
        return [json.loads(line) for line in f]


def complete_rows(folder):
    """Return the log's complete lines while the optimizer may be writing its last one (read only)."""
    path = os.path.join(folder, 'evaluations.jsonl')
    if not os.path.exists(path):
        return []
    with open(path) as f:
        return [json.loads(line) for line in f.read().split('\n')[:-1]]


def test_experiment_runs_over_both_workers_with_an_exact_budget(optimizer, ros_client, tmp_path):
    node, ex = ros_client
    progress = []
    sub = node.create_subscription(ExperimentProgress, '/opt/experiment_progress', progress.append, 10)
    try:
        r = call(ros_client, StartExperiment, '/opt/start_experiment', algorithm='mtmb', budget=600, situations=6,
                 seed=3, config_yaml=analytic_yaml(tmp_path))
        assert r.success, r.message
        assert r.results_dir.startswith(str(tmp_path)) and r.experiment_id in r.results_dir
        busy = call(ros_client, StartExperiment, '/opt/start_experiment', algorithm='random', budget=10,
                    config_yaml=analytic_yaml(tmp_path))
        assert not busy.success and 'experiment is' in busy.message
        st = wait_state(ros_client, {ExperimentStatus.STATE_DONE, ExperimentStatus.STATE_FAILED})
        assert st.state == ExperimentStatus.STATE_DONE, st.message
        end = time.monotonic() + 2.0
        while time.monotonic() < end:
            ex.spin_once(timeout_sec=0.05)
    finally:
        node.destroy_subscription(sub)
    log = rows(r.results_dir)
    assert len(log) == 600 and sorted(x['ask'] for x in log) == list(range(600))
    assert {x['worker'] for x in log} == set(WORKERS)
    summary = json.load(open(os.path.join(r.results_dir, 'summary.json')))
    assert summary['evaluations'] == 600 and summary['algorithm'] == 'mtmb' and summary['seed'] == 3
    assert summary['tasks'] == 12 and summary['state'] == 'done'
    assert st.progress.evaluations == 600 and st.progress.budget == 600
    assert abs(st.progress.tasks_solved_pct - summary['tasks_solved_pct']) < 1e-9
    assert progress and max(p.evaluations for p in progress) == 600
    assert os.path.exists(os.path.join(r.results_dir, 'plots', 'progress.png'))


@pytest.mark.parametrize('fields,match', [
    ({'algorithm': 'cmaes'}, 'unknown algorithm'),
    ({'algorithm': 'mtmb', 'config_yaml': 'experiment: {budget: -5}'}, 'budget'),
    ({'algorithm': 'mtmb', 'config_yaml': 'experiment: [1, 2'}, 'not valid YAML'),
    ({'algorithm': 'mtmb', 'config_yaml': '- 1'}, 'mapping'),
    ({'algorithm': 'mtmb', 'config_yaml': 'variation: {operator: blx}'}, 'operator'),
])
def test_bad_requests_get_an_error_naming_the_problem(optimizer, ros_client, fields, match):
    r = call(ros_client, StartExperiment, '/opt/start_experiment', **fields)
    assert not r.success and match in r.message, r.message
    assert call(ros_client, GetStatus, '/opt/get_status').status.state == ExperimentStatus.STATE_IDLE
    assert optimizer.proc.poll() is None


def test_stop_keeps_partial_results_and_a_restart_resumes(optimizer, ros_client, tmp_path):
    folder = str(tmp_path / 'run')
    r = call(ros_client, StartExperiment, '/opt/start_experiment', algorithm='taskwise', budget=1500,
             situations=5, seed=1, results_dir=folder, config_yaml=analytic_yaml(tmp_path))
    assert r.success, r.message
    wait_state(ros_client, {ExperimentStatus.STATE_RUNNING})
    end = time.monotonic() + 30     # stop once some evaluations are logged (a fixed sleep was flaky under load)
    while not os.path.exists(os.path.join(folder, 'evaluations.jsonl')) or len(rows(folder)) < 50:
        assert time.monotonic() < end
        time.sleep(0.05)
    s = call(ros_client, StopExperiment, '/opt/stop_experiment')
    assert s.success, s.message
    st = wait_state(ros_client, {ExperimentStatus.STATE_IDLE})
    assert 'stopped' in st.message
    summary = json.load(open(os.path.join(folder, 'summary.json')))
    n = summary['evaluations']
    assert summary['state'] == 'stopped' and 0 < n < 1500 and len(rows(folder)) == n
    assert not call(ros_client, StopExperiment, '/opt/stop_experiment').success
    # Resume: the folder alone is enough (its config.yaml holds the experiment).
    r = call(ros_client, StartExperiment, '/opt/start_experiment', results_dir=folder)
    assert r.success, r.message
    st = wait_state(ros_client, {ExperimentStatus.STATE_DONE}, timeout=120)
    log = rows(folder)
    assert len(log) == 1500 and sorted(x['ask'] for x in log) == list(range(1500))
    assert json.load(open(os.path.join(folder, 'summary.json')))['resumed_from'] == n


def test_killed_optimizer_resumes_without_losing_or_repeating(optimizer, ros_client, tmp_path):
    folder = str(tmp_path / 'killed')
    r = call(ros_client, StartExperiment, '/opt/start_experiment', algorithm='mtmb', budget=1500, situations=5,
             seed=2, results_dir=folder, config_yaml=analytic_yaml(tmp_path))
    assert r.success, r.message
    end = time.monotonic() + 30
    while not os.path.exists(os.path.join(folder, 'evaluations.jsonl')) or len(rows(folder)) < 200:
        assert time.monotonic() < end
        time.sleep(0.05)
    os.killpg(optimizer.proc.pid, signal.SIGKILL)
    optimizer.proc.wait(timeout=5)
    n = len(rows(folder))
    assert n < 1500
    optimizer.start()
    # The restarted node resumes the experiment it held, with no request (as under mtmb up's restarts).
    st = wait_responsive(ros_client).status
    assert st.results_dir == folder and st.state != ExperimentStatus.STATE_IDLE, st
    busy = call(ros_client, StartExperiment, '/opt/start_experiment', results_dir=folder)
    assert not busy.success and 'an experiment is' in busy.message, busy.message
    st = wait_state(ros_client, {ExperimentStatus.STATE_DONE}, timeout=120)
    assert st.results_dir == folder
    assert json.load(open(os.path.join(folder, 'summary.json')))['resumed_from'] == n
    log = rows(folder)
    assert len(log) == 1500 and sorted(x['ask'] for x in log) == list(range(1500))
    assert [x['n'] for x in log] == list(range(1, 1501))


def test_one_worker_and_a_seed_give_the_same_archive(analytic_workers, ros_client, tmp_path, results_root):
    archives = []
    for k in range(2):
        proc = start_optimizer('/opt', WORKERS[:1], results_root)
        try:
            wait_for_node('/opt/optimizer_node', proc=proc)
            wait_responsive(ros_client)
            wait_workers(ros_client, 1)          # only the listed worker counts
            folder = str(tmp_path / f'r{k}')
            r = call(ros_client, StartExperiment, '/opt/start_experiment', algorithm='mtmb', budget=150,
                     situations=4, seed=9, results_dir=folder, config_yaml=analytic_yaml(tmp_path))
            assert r.success, r.message
            wait_state(ros_client, {ExperimentStatus.STATE_DONE})
            archives.append(json.load(open(os.path.join(folder, 'archives.json'))))
            assert {x['worker'] for x in rows(folder)} == {WORKERS[0]}
        finally:
            stop_process_group(proc)
    assert archives[0] == archives[1]


def test_cli_starts_waits_and_summarises(optimizer, ros_client, tmp_path):
    folder = str(tmp_path / 'cli')
    r = run_mtmb('experiment', 'start', '--namespace', '/opt', '--algorithm', 'grid', '--budget', '120',
                 '--situations', '3', '--set', analytic_yaml(tmp_path), '--results-dir', folder, '--wait',
                 timeout=120, check=0)
    assert 'done: ' in r.stdout and 'sol/solved' in r.stdout and folder in r.stdout
    assert len(rows(folder)) == json.load(open(os.path.join(folder, 'summary.json')))['evaluations']
    r = run_mtmb('experiment', 'summary', folder, check=0)
    assert r.stdout.splitlines()[1].split()[0] == 'grid'
    r = run_mtmb('experiment', 'stop', '--namespace', '/opt', check=1)
    assert 'no experiment is running' in r.stderr
    r = run_mtmb('experiment', 'start', '--namespace', '/opt', '--algorithm', 'nope', check=1)
    assert 'unknown algorithm' in r.stderr
    r = run_mtmb('experiment', 'status', '--namespace', '/opt', check=0)
    assert 'state: done' in r.stdout
    r = run_mtmb('experiment', 'start', '--namespace', '/opt', '--set', '{experiment: 5}', check=1)
    assert 'config section experiment: expected a mapping, got 5' in r.stderr
    r = run_mtmb('experiment', 'start', '--namespace', '/opt', '--set', '{experiment: [1,', check=1)
    assert '--set: not valid YAML at line 1, column' in r.stderr
    assert optimizer.proc.poll() is None
    # A folder without a summary is reported; the others still get their row.
    empty = tmp_path / 'no-summary'
    empty.mkdir()
    r = run_mtmb('experiment', 'summary', str(empty), folder, check=1)
    assert 'no-summary/summary.json: no readable summary.json' in r.stderr
    assert r.stdout.splitlines()[1].split()[0] == 'grid'


def test_kill_and_stop_during_preparation_then_resume_that_experiment(optimizer, ros_client, tmp_path):
    # Talos situations take seconds each to prepare: the folder (identity, config) is there before the first.
    folder = str(tmp_path / 'prep')
    yaml_text = json.dumps({'experiment': {'family': 'talos', 'situations': 30, 'situation_seed': 11,
                                           'results_root': str(tmp_path)}})
    r = call(ros_client, StartExperiment, '/opt/start_experiment', algorithm='random', budget=77, seed=5,
             results_dir=folder, config_yaml=yaml_text)
    assert r.success, r.message
    ident = json.load(open(os.path.join(folder, 'identity.json')))
    assert (ident['algorithm'], ident['budget'], ident['seed'], ident['situations']) == ('random', 77, 5, 30)
    os.killpg(optimizer.proc.pid, signal.SIGKILL)
    optimizer.proc.wait(timeout=5)
    optimizer.start()
    # The restarted node resumes that experiment's preparation by itself.
    st = wait_responsive(ros_client).status
    assert st.state == ExperimentStatus.STATE_RUNNING and 'situation' in st.message and st.results_dir == folder
    assert json.load(open(os.path.join(folder, 'identity.json'))) == ident
    # The stop ends with the situation being prepared (a second or so): the start right after it must find
    # the experiment stopping, so its client is matched before the stop (no discovery delay in between).
    starter = ready_client(ros_client, StartExperiment, '/opt/start_experiment')
    try:
        s = call(ros_client, StopExperiment, '/opt/stop_experiment')
        assert s.success and 'preparation' in s.message, s.message
        busy = ask(ros_client, starter, StartExperiment.Request(algorithm='random', budget=5))
    finally:
        ros_client[0].destroy_client(starter)
    assert not busy.success and 'stopping' in busy.message, busy.message
    st = wait_state(ros_client, {ExperimentStatus.STATE_IDLE}, timeout=120)
    assert 'stopped while preparing' in st.message and folder in st.message
    assert optimizer.proc.poll() is None


def test_results_outside_the_root_are_refused_and_nothing_is_written(optimizer, ros_client, tmp_path_factory):
    outside = str(tmp_path_factory.mktemp('outside-root', numbered=True))
    # The optimizer's root is pytest's base temp; its parent is outside it.
    parent = os.path.dirname(str(tmp_path_factory.getbasetemp()))
    for results_dir in (parent, os.path.join(parent, 'x'), '/', '/etc', '/dev/null'):
        r = call(ros_client, StartExperiment, '/opt/start_experiment', algorithm='random', budget=5,
                 results_dir=results_dir)
        assert not r.success and 'outside the results root' in r.message, (results_dir, r.message)
    r = call(ros_client, StartExperiment, '/opt/start_experiment', algorithm='random', budget=5,
             results_dir=outside)
    assert not r.success and 'not an experiment folder' in r.message, r.message
    assert os.listdir(outside) == [] and not os.path.exists(os.path.join(parent, 'x'))


def test_the_status_counts_the_workers_as_they_come_and_go(analytic_workers, ros_client, tmp_path, results_root):
    proc = start_optimizer('/opt', WORKERS + ('/late',), results_root)
    late = None
    try:
        wait_for_node('/opt/optimizer_node', proc=proc)
        wait_responsive(ros_client)
        r = call(ros_client, StartExperiment, '/opt/start_experiment', algorithm='random', budget=100000,
                 situations=3, config_yaml=analytic_yaml(tmp_path))
        assert r.success, r.message

        def wait_message(text, timeout=60.0):
            end = time.monotonic() + timeout
            while True:
                st = call(ros_client, GetStatus, '/opt/get_status').status
                if text in st.message:
                    return st
                assert time.monotonic() < end, f'status {st.message!r}, expected {text!r}'
                time.sleep(0.2)
        wait_message('running on 2 worker(s)')
        late = start_node_process('mtmb_ros.nodes.analytic_worker', '/late', '-p', 'delay:=0.003')
        wait_for_node('/late/analytic_worker', proc=late)
        wait_message('running on 3 worker(s)')
        # Counted is not yet used: stop it once an episode of its own is in the log (else the race is lost on
        # a loaded machine, the worker stopped before its first result).
        end = time.monotonic() + 60.0
        while '/late' not in {x['worker'] for x in complete_rows(r.results_dir)}:
            assert time.monotonic() < end, 'no episode of the late worker in the log'
            time.sleep(0.2)
        stop_process_group(late)
        wait_message('running on 2 worker(s)')
        assert call(ros_client, StopExperiment, '/opt/stop_experiment').success
        wait_state(ros_client, {ExperimentStatus.STATE_IDLE})
        log = rows(r.results_dir)
        assert len({x['ask'] for x in log}) == len(log) and '/late' in {x['worker'] for x in log}
    finally:
        if late is not None and late.poll() is None:
            stop_process_group(late)
        stop_process_group(proc)
