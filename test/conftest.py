"""Test session fixtures: real nodes started and stopped, a client context, no process left behind.

The session set-up and the plain helpers are in :mod:`ros_session` (imported first: it sets the ROS
environment before anything imports rclpy).
"""

import os
import signal
import subprocess
import sys
import time

import pytest
from ros_session import FIXTURE_NODE, popen, session_processes, start_node_process, stop_process_group, \
    test_env, wait_for_node


@pytest.fixture
def start_fixture_node():
    """Return a factory that starts the fixture node (name, namespace, params) and waits for it."""
    started = []

    def start(name='fixture', namespace='/', wait=True, **params):
        argv = [sys.executable, FIXTURE_NODE, '--ros-args', '-r', f'__node:={name}', '-r', f'__ns:={namespace}']
        for key, value in params.items():
            argv += ['-p', f'{key}:={value}']
        proc = popen(argv, env=test_env(), start_new_session=True, stdin=subprocess.DEVNULL,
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
    proc = popen([sys.executable, FIXTURE_NODE, '--ros-args', '-r', '__node:=fixture',
                  '-r', f'__ns:={ns}', '-p', 'rate:=20.0'],
                 env=test_env(), start_new_session=True, stdin=subprocess.DEVNULL,
                 stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        wait_for_node(f'{ns}/fixture', proc=proc)
        yield ns
    finally:
        stop_process_group(proc)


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
