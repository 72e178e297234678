"""Many hosts: ``mtmb up``'s discovery-server and worker-host options.

The run over network namespaces is test/bench/test_partition.py.
"""

import os
import sys

import pytest

from mtmb_ros import ros_env
from mtmb_ros.cli import discovery, launch_plan, supervisor
from mtmb_ros.cli.ros_tools import CliError

REGISTRY = {'optimizer_node': 'mtmb_ros.nodes.optimizer_node:main', 'worker': 'mtmb_ros.nodes.worker:main',
            'analytic_worker': 'mtmb_ros.nodes.analytic_worker:main'}
CONFIG = {'launch': {'nodes': [{'executable': 'optimizer_node'},
                               {'executable': 'analytic_worker', 'per_worker': True}]}}


def test_a_worker_host_runs_its_workers_only_in_its_own_namespace():
    specs, _ = launch_plan.plan_nodes(CONFIG, workers=2, registry=REGISTRY, workers_only=True, prefix='hostb/')
    assert [s.label for s in specs] == ['/hostb/worker_0/analytic_worker', '/hostb/worker_1/analytic_worker']
    assert all(s.worker for s in specs)
    specs, _ = launch_plan.plan_nodes({}, workers=1, registry=REGISTRY, prefix='/a/b')
    assert [s.label for s in specs] == ['/optimizer_node', '/a/b/worker_0/worker']
    # --workers 0: an optimizer host without workers; the config's launch.workers stays >= 1.
    assert [s.label for s in launch_plan.plan_nodes(CONFIG, workers=0, registry=REGISTRY)[0]] == ['/optimizer_node']
    with pytest.raises(CliError, match='positive integer'):
        launch_plan.plan_nodes({'launch': {'workers': 0}}, registry=REGISTRY)
    for bad in ('1host', 'a-b', '/x/9'):
        with pytest.raises(CliError, match='letters, digits and _'):
            launch_plan.plan_nodes({}, workers=1, registry=REGISTRY, prefix=bad)


def test_serving_discovery_starts_the_venv_server_and_points_the_nodes_at_it():
    env = {'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST'}
    spec = discovery.configure(env, None, '10.203.0.1:11900')
    assert env['ROS_DISCOVERY_SERVER'] == '10.203.0.1:11900' and env['ROS_SUPER_CLIENT'] == 'TRUE'
    argv = spec.argv()
    exe = os.path.join(sys.prefix, 'bin', 'fast-discovery-server')
    assert argv[0] == 'env' and argv[2:] == [exe, '-i', '0', '-l', '10.203.0.1', '-p', '11900']
    assert spec.expected() == [] and not spec.worker          # nothing to wait for on the graph; fatal if it dies
    assert os.path.exists(exe)
    env = {}
    discovery.configure(env, None, '11811')                   # every interface; this host's nodes use loopback
    assert env['ROS_DISCOVERY_SERVER'] == '127.0.0.1:11811'
    env = {}
    assert discovery.configure(env, '10.0.0.5:11811;10.0.0.6:11811', None) is None
    assert env['ROS_DISCOVERY_SERVER'] == '10.0.0.5:11811;10.0.0.6:11811'


@pytest.mark.parametrize('servers, serve, message', [
    (None, 'host:11811', 'IPv4 address'), (None, '1.2.3.4:99999', 'not in 1..65535'), (';', None, 'empty list'),
    ('1.2.3.4:x', None, 'not ADDR:PORT'),
])
def test_bad_discovery_options_are_refused(servers, serve, message):
    with pytest.raises(CliError, match=message):
        discovery.configure({}, servers, serve)


def test_a_discovery_server_with_discovery_off_is_refused():
    with pytest.raises(CliError, match='OFF limits every process to itself'):
        discovery.configure({'ROS_AUTOMATIC_DISCOVERY_RANGE': 'OFF'}, '10.0.0.5:11811', None)


def test_the_optimizer_is_a_super_client_and_the_workers_plain_clients(tmp_path, monkeypatch):
    specs, _ = launch_plan.plan_nodes(CONFIG, workers=1, registry=REGISTRY)
    assert [s.executable for s in specs] == ['optimizer_node', 'analytic_worker']
    envs = []

    class Popen:
        def __init__(self, argv, env, **kw):
            envs.append(env)
            self.pid = 1
    monkeypatch.setattr(supervisor.subprocess, 'Popen', Popen)
    for server in ({}, {'ROS_DISCOVERY_SERVER': '10.0.0.5:11811'}):
        envs.clear()
        launcher = supervisor.Launcher(specs, log_dir=str(tmp_path), env=ros_env.child_env(server),
                                       registry=REGISTRY)
        for spec in specs:
            launcher._spawn(spec)
        opt, worker = envs
        assert opt['ROS_AUTOMATIC_DISCOVERY_RANGE'] == worker['ROS_AUTOMATIC_DISCOVERY_RANGE'] == 'LOCALHOST'
        if server:
            assert opt['ROS_SUPER_CLIENT'] == 'TRUE' and worker['ROS_SUPER_CLIENT'] == 'FALSE'
        else:
            assert 'ROS_SUPER_CLIENT' not in opt and 'ROS_SUPER_CLIENT' not in worker
