"""The graph tools against a real running fixture node (in-process calls of ``mtmb``, plus a few real runs)."""

import os
import re
import subprocess
import sys
import threading

from conftest import mtmb_inproc, run_mtmb, test_env as ros_test_env
import yaml

from mtmb_ros.cli.ros_tools import hz_report, Session


# List commands run as real processes: like a user's, each is the first ROS participant of its process.
def test_node_list(module_fixture_node):
    r = run_mtmb('node', 'list', check=0)
    out = r.stdout
    assert f'{module_fixture_node}/fixture' in out.splitlines()
    assert not any(line.rsplit('/', 1)[-1].startswith('_') for line in out.splitlines())  # hidden nodes


def test_topic_list_and_info(module_fixture_node):
    out = run_mtmb('topic', 'list', '-t', check=0).stdout
    assert f'{module_fixture_node}/chatter [std_msgs/msg/String]' in out.splitlines()
    assert f'{module_fixture_node}/contact_targets [mtmb_interfaces/msg/ContactTargets]' in out.splitlines()
    code, out = mtmb_inproc('topic', 'info', f'{module_fixture_node}/chatter')
    assert code == 0 and out.splitlines() == ['Type: std_msgs/msg/String', 'Publisher count: 1',
                                              'Subscription count: 0']


def test_topic_echo_once(module_fixture_node):
    code, out = mtmb_inproc('topic', 'echo', '--once', f'{module_fixture_node}/chatter')
    assert code == 0
    body, end = out.rsplit('---', 1)
    assert re.fullmatch(r'hello \d+', yaml.safe_load(body)['data'])


def test_topic_echo_custom_message_count(module_fixture_node):
    code, out = mtmb_inproc('topic', 'echo', f'{module_fixture_node}/contact_targets',
                            'mtmb_interfaces/msg/ContactTargets', '--count', '2')
    assert code == 0
    docs = [yaml.safe_load(d) for d in out.split('---') if d.strip()]
    assert len(docs) == 2
    assert docs[0]['hands'] == 1 and docs[0]['command'] == [0.1, 0.2, 0.3, 0.4]
    assert docs[1]['right']['x'] > docs[0]['right']['x']


def test_topic_hz_measures_the_known_rate(module_fixture_node):
    code, out = mtmb_inproc('topic', 'hz', f'{module_fixture_node}/chatter', '--reports', '1')
    assert code == 0
    rate = float(re.search(r'average rate: ([\d.]+)', out).group(1))
    assert abs(rate - 20.0) < 2.0, out
    assert re.search(r'min: [\d.]+s max: [\d.]+s std dev: [\d.]+s window: \d+', out)


def test_hz_report_format():
    assert hz_report([0.0], 10) is None
    text = hz_report([0.0, 0.1, 0.2, 0.3], 10)
    assert text.startswith('average rate: 10.000\n\tmin: 0.100s max: 0.100s std dev: 0.00000s window: 4')


def test_service_list_and_call(module_fixture_node):
    ns = module_fixture_node
    out = run_mtmb('service', 'list', '-t', check=0).stdout
    assert f'{ns}/set_flag [std_srvs/srv/SetBool]' in out.splitlines()
    assert not any('/_' in line for line in out.splitlines())  # hidden services are not listed
    code, out = mtmb_inproc('service', 'call', f'{ns}/set_flag', 'std_srvs/srv/SetBool', '{data: true}')
    assert code == 0
    assert 'requester: making request: std_srvs.srv.SetBool_Request(data=True)' in out
    assert "response:\nstd_srvs.srv.SetBool_Response(success=True, message='flag=True')" in out


def test_service_call_with_project_interface(module_fixture_node):
    code, out = mtmb_inproc('service', 'call', f'{module_fixture_node}/run_episode',
                            'mtmb_interfaces/srv/RunEpisode', '{situation: {id: 9}, hands: 1, command: [1, 2.5]}')
    assert code == 0
    assert "message='fitness=3.5'" in out and 'episode=1009' in out


def test_service_call_bad_input_gives_one_error_line(module_fixture_node, capsys):
    ns = module_fixture_node
    cases = [
        (('service', 'call', f'{ns}/set_flag', 'std_srvs/srv/SetBool', '{data: true'), 'malformed YAML'),
        (('service', 'call', f'{ns}/set_flag', 'std_srvs/srv/SetBool', '{dat: true}'), "unknown field 'dat'"),
        (('service', 'call', f'{ns}/set_flag', 'std_srvs/srv/Trigger'), 'has type std_srvs/srv/SetBool'),
        (('service', 'call', f'{ns}/set_flag', 'std_srvs/srv/Nope'), 'unknown interface'),
        (('service', 'call', f'{ns}/set_flag', 'std_msgs/msg/String'), 'not a service type'),
        (('service', 'call', '/no_such_service', 'std_srvs/srv/SetBool', '--timeout', '0.5'), 'not available'),
    ]
    for args, message in cases:
        capsys.readouterr()
        code, _out = mtmb_inproc(*args)
        err = capsys.readouterr().err
        assert code == 1, args
        assert err.startswith('mtmb: error: ') and message in err and err.count('\n') == 1, (args, err)


def test_service_call_bad_yaml_real_process(module_fixture_node):
    r = run_mtmb('service', 'call', f'{module_fixture_node}/set_flag', 'std_srvs/srv/SetBool', '{data: [')
    assert r.returncode == 1
    assert r.stderr.startswith('mtmb: error: malformed YAML') and r.stderr.count('\n') == 1
    assert 'Traceback' not in r.stderr + r.stdout
    r = run_mtmb('service', 'call', '/nowhere', 'std_srvs/srv/SetBool', '{data: true}', '--timeout', '0.3')
    assert r.returncode == 1 and "service '/nowhere' is not available" in r.stderr
    assert 'Traceback' not in r.stderr


def test_param_get_set_list(module_fixture_node):
    node = f'{module_fixture_node}/fixture'
    assert mtmb_inproc('param', 'get', node, 'rate') == (0, 'Double value is: 20.0\n')
    assert mtmb_inproc('param', 'set', node, 'greeting', 'bonjour') == (0, 'Set parameter successful\n')
    assert mtmb_inproc('param', 'get', node, 'greeting') == (0, 'String value is: bonjour\n')
    code, out = mtmb_inproc('topic', 'echo', '--once', f'{module_fixture_node}/chatter')
    assert yaml.safe_load(out.split('---')[0])['data'].startswith('bonjour ')
    code, out = mtmb_inproc('param', 'list', node)
    assert code == 0 and {'  rate', '  greeting', '  exit_after', '  use_sim_time'} <= set(out.splitlines())
    mtmb_inproc('param', 'set', node, 'greeting', 'hello')


def test_param_errors(module_fixture_node, capsys):
    node = f'{module_fixture_node}/fixture'
    code, _ = mtmb_inproc('param', 'get', node, 'nope')
    assert code == 1 and "parameter 'nope' is not set" in capsys.readouterr().err
    code, _ = mtmb_inproc('param', 'set', node, 'rate', 'fast')  # a string for a double parameter
    assert code == 1 and 'Setting parameter failed' in capsys.readouterr().err
    code, _ = mtmb_inproc('param', 'get', '/nobody', 'rate', '--timeout', '0.3')
    assert code == 1 and "node '/nobody' not found" in capsys.readouterr().err


def test_topic_pub_reaches_a_subscriber():
    from std_msgs.msg import String
    got = []
    with Session('_test_sub') as s:
        s.node.create_subscription(String, '/pub_test', lambda m: got.append(m.data), 10)
        proc = subprocess.Popen([sys.executable, '-m', 'mtmb_ros.cli.main', 'topic', 'pub', '--times', '3',
                                 '-r', '20', '/pub_test', 'std_msgs/msg/String', "{data: 'hi'}"],
                                env=ros_test_env(), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        done = threading.Event()
        threading.Thread(target=lambda: (proc.wait(), done.set()), daemon=True).start()
        try:
            assert s.spin_until(lambda: len(got) >= 3 and done.is_set(), 15.0), got
        finally:
            if proc.poll() is None:
                proc.kill()
            out, err = proc.communicate()
    assert proc.returncode == 0, err
    assert got == ['hi', 'hi', 'hi']
    assert out.startswith('publisher: beginning loop\npublishing #1: std_msgs.msg.String(data=')


def test_interface_list_show_package(capsys):
    code, out = mtmb_inproc('interface', 'list')
    lines = out.splitlines()
    assert code == 0 and lines[0] == 'Messages:' and 'Services:' in lines and 'Actions:' in lines
    assert '    mtmb_interfaces/msg/Situation' in lines and '    mtmb_interfaces/srv/RunEpisode' in lines
    assert '    std_srvs/srv/SetBool' in lines
    code, out = mtmb_inproc('interface', 'package', 'mtmb_interfaces')
    assert code == 0 and len(out.split()) == 15
    code, out = mtmb_inproc('interface', 'show', 'mtmb_interfaces/msg/Fault')
    assert code == 0 and 'uint8 AMPUTATED=3' in out and 'string joint' in out
    code, _ = mtmb_inproc('interface', 'show', 'mtmb_interfaces/msg/Nope')
    assert code == 1 and 'unknown interface' in capsys.readouterr().err


def test_interface_list_real_process_and_timing():
    r = run_mtmb('interface', 'list', '-m', check=0)
    assert '    mtmb_interfaces/msg/EpisodeResult' in r.stdout.splitlines() and 'Services:' not in r.stdout


def test_environment_reaches_the_tools():
    assert os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] == 'LOCALHOST'
