"""The graph session of the ROS commands (``mtmb_ros.cli.ros_tools``)."""

from ros_session import DISCOVERY, run_mtmb, TEST_DOMAIN, test_env as ros_test_env

from mtmb_ros.cli.ros_tools import Session


def test_the_tools_join_the_domain_of_their_environment(module_fixture_node):
    # In-process, a session's context is on the test session's domain; a real `mtmb` process started with the
    # test environment sees the fixture node, and the same process on another domain does not.
    with Session() as s:
        assert s.context.get_domain_id() == TEST_DOMAIN
        assert s.spin_until(lambda: f'{module_fixture_node}/fixture' in s.node_names(), 15.0)
    here = run_mtmb('node', 'list', '--spin-time', DISCOVERY, check=0).stdout.splitlines()
    assert f'{module_fixture_node}/fixture' in here
    other = ros_test_env(ROS_DOMAIN_ID=str(TEST_DOMAIN + 110))      # 111..211: outside every test session's
    assert other['ROS_AUTOMATIC_DISCOVERY_RANGE'] == 'LOCALHOST'
    elsewhere = run_mtmb('node', 'list', '--spin-time', '2', env=other, check=0).stdout.splitlines()
    assert f'{module_fixture_node}/fixture' not in elsewhere


def test_a_session_closes_its_context():
    s = Session('_test_session')
    with s:
        assert s.context.ok() and s.node.get_name() == '_test_session'
    assert not s.context.ok()
    s.close()                      # idempotent
