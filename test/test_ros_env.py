"""The project's ROS network environment (mtmb_ros.ros_env)."""

import os
import subprocess
import sys

from mtmb_ros import ros_env


def test_defaults_fill_unset_variables():
    env = ros_env.child_env({})
    assert env['ROS_AUTOMATIC_DISCOVERY_RANGE'] == 'LOCALHOST'
    assert env['ROS_DOMAIN_ID'] == str(ros_env.PROJECT_DOMAIN_ID)
    assert env['AMENT_PREFIX_PATH'] == sys.prefix


def test_user_settings_are_kept():
    base = {'ROS_AUTOMATIC_DISCOVERY_RANGE': 'SUBNET', 'ROS_DOMAIN_ID': '7', 'AMENT_PREFIX_PATH': '/x'}
    env = ros_env.child_env(base)
    assert env == base
    assert base == {'ROS_AUTOMATIC_DISCOVERY_RANGE': 'SUBNET', 'ROS_DOMAIN_ID': '7', 'AMENT_PREFIX_PATH': '/x'}


def test_empty_range_counts_as_unset():
    assert ros_env.child_env({'ROS_AUTOMATIC_DISCOVERY_RANGE': ''})['ROS_AUTOMATIC_DISCOVERY_RANGE'] == 'LOCALHOST'


def test_forced_domain_for_tests():
    env = ros_env.child_env({'ROS_DOMAIN_ID': '7'}, domain_id=12, force_domain=True, FOO=1)
    assert env['ROS_DOMAIN_ID'] == '12' and env['FOO'] == '1'


def test_test_domain_ids_are_in_range_and_never_0_or_the_project_domain():
    ids = {ros_env.test_domain_id(pid) for pid in range(1, 5000)}
    assert ids <= set(range(1, ros_env.TEST_DOMAIN_SPAN + 1))
    assert 0 not in ids and ros_env.PROJECT_DOMAIN_ID not in ids


def test_this_session_runs_on_its_own_domain():
    # The domain rclpy really joins, in this process and in a process started with the tests' environment:
    # the session's own (reserved through the domain coordinator), never 0 or the project's, localhost discovery.
    import rclpy
    from ros_session import TEST_DOMAIN as domain
    assert domain not in (0, ros_env.PROJECT_DOMAIN_ID)
    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    try:
        assert ctx.get_domain_id() == domain
    finally:
        ctx.try_shutdown()
    code = 'import rclpy; c = rclpy.Context(); rclpy.init(context=c); print(c.get_domain_id()); c.try_shutdown()'
    env = ros_env.child_env(domain_id=domain, force_domain=True)      # as test/conftest.py's test_env()
    assert env['ROS_AUTOMATIC_DISCOVERY_RANGE'] == 'LOCALHOST'
    out = subprocess.run([sys.executable, '-c', code], env=env, capture_output=True, text=True, check=True)
    assert out.stdout.split() == [str(domain)]


def test_a_second_session_never_gets_this_sessions_domain():
    # The coordinator holds this session's domain: another session starting its search there gets another one.
    import domain_coordinator
    from ros_session import TEST_DOMAIN
    free = [d for d in range(1, ros_env.TEST_DOMAIN_SPAN + 1) if d != ros_env.PROJECT_DOMAIN_ID]
    pid = next(p for p in range(1, 10 ** 6) if ros_env.test_domain_id(p) == TEST_DOMAIN)
    with domain_coordinator.domain_id(selector=ros_env.test_domain_ids(pid)) as other:
        assert other != TEST_DOMAIN and other in free


def test_ros_env_does_not_import_rclpy():
    code = 'import sys, mtmb_ros.ros_env, mtmb_ros.cli.main; assert "rclpy" not in sys.modules, "rclpy imported"'
    subprocess.run([sys.executable, '-c', code], check=True)


def test_mtmb_sets_the_defaults_before_rclpy(tmp_path):
    # The entry script with no ROS variables at all: it must apply LOCALHOST and the project domain.
    env = {k: v for k, v in os.environ.items() if not k.startswith(('ROS_', 'AMENT_'))}
    code = ('import os, sys; from mtmb_ros.cli import main as m; m.main(["interface", "package", "std_srvs"]); '
            'print(os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"], os.environ["ROS_DOMAIN_ID"], '
            '"rclpy" in sys.modules)')
    out = subprocess.run([sys.executable, '-c', code], env=env, capture_output=True, text=True, check=True)
    assert 'std_srvs/srv/SetBool' in out.stdout
    assert out.stdout.splitlines()[-1] == f'LOCALHOST {ros_env.PROJECT_DOMAIN_ID} True'
