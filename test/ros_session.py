"""Helpers of the test session: its own ROS domain, localhost discovery, and starting and stopping real nodes.

Importing this module sets the session up, before any test module imports rclpy: the session's
``ROS_DOMAIN_ID`` (derived from the pid, in 1..101, never 0) replaces whatever the user set, and
``ROS_AUTOMATIC_DISCOVERY_RANGE`` defaults to LOCALHOST. Every process the tests start carries
``MTMB_TEST_SESSION=<pid>``; at the end of the session none may remain (``conftest.no_leaked_processes``).

Test modules import these helpers from here (``from ros_session import ...``), never from ``conftest``:
every conftest.py is imported as the module ``conftest``, so which one a ``from conftest import`` gets
depends on which directories pytest has collected.
"""

import io
import os
import signal
import subprocess
import sys
import tempfile
import time

from mtmb_ros import ros_env
from mtmb_ros.procs import die_with_parent

try:        # a domain no other test session on this machine holds (pytest-xdist workers, other checkouts)
    import domain_coordinator
    _DOMAIN = domain_coordinator.domain_id(selector=ros_env.test_domain_ids())
    TEST_DOMAIN = _DOMAIN.__enter__()       # held until this process ends
except ImportError:
    TEST_DOMAIN = ros_env.test_domain_id()
SESSION_MARK = str(os.getpid())
LOG_DIR = tempfile.mkdtemp(prefix='mtmb-test-log-')
ros_env.apply(domain_id=TEST_DOMAIN, force_domain=True)
os.environ['ROS_LOG_DIR'] = LOG_DIR
os.environ['MTMB_TEST_SESSION'] = SESSION_MARK

HERE = os.path.dirname(os.path.abspath(__file__))
FIXTURE_NODE = os.path.join(HERE, 'fixtures', 'fixture_node.py')
#: ``--spin-time`` of list commands run against a node known to be up: they return once the graph is stable,
#: but on a loaded CI machine discovering a participant has taken longer than the 3.5 s default.
DISCOVERY = 20.0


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


def spin_until_quiet(ex, count, quiet=1.0, timeout=30.0):
    """Spin ``ex`` until ``count()`` (messages taken so far) has not grown for ``quiet`` s, ``timeout`` at most.

    One ``spin_once`` runs at most one callback: after a fast episode, an executor that a loaded machine left
    behind still holds queued messages that a fixed number of spins would leave untaken.
    """
    end = time.monotonic() + timeout
    last, since = count(), time.monotonic()
    while time.monotonic() < end and time.monotonic() - since < quiet:
        ex.spin_once(timeout_sec=0.02)
        n = count()
        if n != last:
            last, since = n, time.monotonic()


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


def alive(pid):
    """Return True if process ``pid`` exists and is not a zombie."""
    try:
        with open(f'/proc/{pid}/stat') as f:
            return f.read().split(')')[-1].split()[0] != 'Z'
    except OSError:
        return False


def popen(argv, **kwargs):
    """Start a process of the tests: its own process group, and SIGTERMed by the kernel if pytest dies.

    The session's clean-up stops what the tests start; when pytest itself is killed that clean-up never runs,
    and the parent-death signal is what stops the nodes instead of leaving them on the domain.
    """
    kwargs.setdefault('start_new_session', True)
    return subprocess.Popen(argv, preexec_fn=die_with_parent, **kwargs)


def start_node_process(module, namespace, *ros_args):
    """Start ``python -m module`` in ``namespace``; return the process (its own process group)."""
    argv = [sys.executable, '-m', module, '--ros-args', '-r', f'__ns:={namespace}', *ros_args]
    return popen(argv, env=test_env(), stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                 stderr=subprocess.DEVNULL)
