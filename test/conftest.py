"""Test session set-up: a ROS domain of its own, localhost discovery, helpers that start and stop real nodes.

This runs before any test module imports rclpy: the session's ``ROS_DOMAIN_ID`` (derived from the pid, in
1..101, never 0) replaces whatever the user set, and ``ROS_AUTOMATIC_DISCOVERY_RANGE`` defaults to LOCALHOST.
Every process the tests start carries ``MTMB_TEST_SESSION=<pid>``; at the end of the session none may remain.
"""

import io
import os
import signal
import subprocess
import sys
import tempfile
import time

import pytest

from mtmb_ros import ros_env

TEST_DOMAIN = ros_env.test_domain_id()
SESSION_MARK = str(os.getpid())
LOG_DIR = tempfile.mkdtemp(prefix='mtmb-test-log-')
ros_env.apply(domain_id=TEST_DOMAIN, force_domain=True)
os.environ['ROS_LOG_DIR'] = LOG_DIR
os.environ['MTMB_TEST_SESSION'] = SESSION_MARK

HERE = os.path.dirname(os.path.abspath(__file__))
FIXTURE_NODE = os.path.join(HERE, 'fixtures', 'fixture_node.py')


def test_env(**extra):
    """Return the environment for processes started by tests."""
    return ros_env.child_env(domain_id=TEST_DOMAIN, force_domain=True, MTMB_TEST_SESSION=SESSION_MARK, **extra)


def session_processes():
    """Return the pids (other than this one) whose environment carries this session's mark."""
    mark = f'MTMB_TEST_SESSION={SESSION_MARK}'.encode()
    found = []
    for entry in os.listdir('/proc'):
        if not entry.isdigit() or int(entry) == os.getpid():
            continue
        try:
            with open(f'/proc/{entry}/environ', 'rb') as f:
                if mark in f.read().split(b'\0'):
                    with open(f'/proc/{entry}/stat', 'rb') as s:
                        if s.read().split(b')')[-1].split()[0] != b'Z':
                            found.append(int(entry))
        except OSError:
            continue
    return found


def stop_process_group(proc, timeout=5.0):
    """Stop proc's process group: SIGINT, then SIGKILL; always reap."""
    for sig, wait in ((signal.SIGINT, timeout), (signal.SIGKILL, 2.0)):
        if proc.poll() is not None:
            break
        try:
            os.killpg(proc.pid, sig)
        except ProcessLookupError:
            break
        try:
            proc.wait(timeout=wait)
        except subprocess.TimeoutExpired:
            continue
    try:
        os.killpg(proc.pid, signal.SIGKILL)  # leftovers of the group, if any
    except ProcessLookupError:
        pass
    proc.wait(timeout=2.0)


def wait_for_node(full_name, timeout=15.0, proc=None):
    """Wait until full_name is on the graph; fail if proc exits first or at timeout."""
    from mtmb_ros.cli.ros_tools import Session
    with Session() as s:
        end = time.monotonic() + timeout
        while full_name not in s.node_names(include_hidden=True):
            assert proc is None or proc.poll() is None, f'{full_name} exited with {proc.returncode}'
            assert time.monotonic() < end, f'{full_name} not on the graph after {timeout} s'
            s.executor.spin_once(timeout_sec=0.05)


@pytest.fixture
def start_fixture_node():
    """Return a factory that starts the fixture node (name, namespace, params) and waits for it."""
    started = []

    def start(name='fixture', namespace='/', wait=True, **params):
        argv = [sys.executable, FIXTURE_NODE, '--ros-args', '-r', f'__node:={name}', '-r', f'__ns:={namespace}']
        for key, value in params.items():
            argv += ['-p', f'{key}:={value}']
        proc = subprocess.Popen(argv, env=test_env(), start_new_session=True, stdin=subprocess.DEVNULL,
                                stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
        started.append(proc)
        if wait:
            wait_for_node(namespace.rstrip('/') + '/' + name, proc=proc)
        return proc

    try:
        yield start
    finally:
        for proc in started:
            stop_process_group(proc)
            if proc.stderr:
                proc.stderr.close()


@pytest.fixture(scope='module')
def module_fixture_node():
    """One fixture node for a whole module: /<module ns>/fixture at 20 Hz; yields its namespace."""
    ns = f'/t{os.getpid()}'
    proc = subprocess.Popen([sys.executable, FIXTURE_NODE, '--ros-args', '-r', '__node:=fixture',
                             '-r', f'__ns:={ns}', '-p', 'rate:=20.0'],
                            env=test_env(), start_new_session=True, stdin=subprocess.DEVNULL,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        wait_for_node(f'{ns}/fixture', proc=proc)
        yield ns
    finally:
        stop_process_group(proc)


def run_mtmb(*args, timeout=30.0, env=None, check=None):
    """Run the real ``mtmb`` entry point (this venv's script) in a subprocess; return CompletedProcess."""
    exe = os.path.join(os.path.dirname(sys.executable), 'mtmb')
    cmd = [exe] if os.path.exists(exe) else [sys.executable, '-m', 'mtmb_ros.cli.main']
    result = subprocess.run(cmd + [str(a) for a in args], env=env or test_env(), capture_output=True, text=True,
                            timeout=timeout, stdin=subprocess.DEVNULL)
    if check is not None:
        assert result.returncode == check, (result.returncode, result.stdout, result.stderr)
    return result


def mtmb_inproc(*args):
    """Run ``mtmb`` in this process; return (exit code, stdout text). stderr goes to capsys."""
    from mtmb_ros.cli.main import main
    out = io.StringIO()
    code = main([str(a) for a in args], out=out)
    return code, out.getvalue()


@pytest.fixture(autouse=True, scope='session')
def no_leaked_processes():
    """At the end of the session, no process started by the tests may remain (they are killed, then fail)."""
    yield
    deadline = time.monotonic() + 5.0
    left = session_processes()
    while left and time.monotonic() < deadline:
        time.sleep(0.1)
        left = session_processes()
    for pid in left:
        try:
            os.kill(pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
    assert not left, f'processes left running by the tests: {left}'


# -- workers for the node tests (test/nodes) ---------------------------------------------------------
def start_node_process(module, namespace, *ros_args):
    """Start ``python -m module`` in ``namespace``; return the process (its own process group)."""
    argv = [sys.executable, '-m', module, '--ros-args', '-r', f'__ns:={namespace}', *ros_args]
    return subprocess.Popen(argv, env=test_env(), start_new_session=True, stdin=subprocess.DEVNULL,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)


@pytest.fixture(scope='module')
def composed_worker():
    """Start a composed worker (sim_node + wbc_node in one process) in /w0."""
    proc = start_node_process('mtmb_ros.nodes.worker', '/w0')
    try:
        wait_for_node('/w0/sim_node', timeout=60.0, proc=proc)
        wait_for_node('/w0/wbc_node', timeout=60.0, proc=proc)
        yield '/w0', proc
    finally:
        stop_process_group(proc)


@pytest.fixture
def separate_worker():
    """sim_node and wbc_node as two processes in /w1; yields (namespace, {'sim': proc, 'wbc': proc})."""
    procs = {'sim': start_node_process('mtmb_ros.nodes.sim_node', '/w1', '-p', 'step_timeout:=1.0'),
             'wbc': start_node_process('mtmb_ros.nodes.wbc_node', '/w1')}
    try:
        wait_for_node('/w1/sim_node', timeout=60.0, proc=procs['sim'])
        wait_for_node('/w1/wbc_node', timeout=60.0, proc=procs['wbc'])
        yield '/w1', procs
    finally:
        for p in procs.values():
            stop_process_group(p)


@pytest.fixture(scope='module')
def ros_client():
    """Give the test process an rclpy context, a client node and its executor."""
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    node = rclpy.create_node('episode_test_client', context=ctx)
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(node)
    try:
        yield node, ex
    finally:
        ex.shutdown()
        node.destroy_node()
        rclpy.shutdown(context=ctx)
