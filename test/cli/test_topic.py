"""``mtmb topic list|info|echo|hz|pub`` against a real fixture node (in-process calls of ``mtmb``, and real runs)."""

import re
import subprocess
import sys
import threading

from ros_session import DISCOVERY, mtmb_inproc, popen, run_mtmb, test_env as ros_test_env
import yaml

from mtmb_ros.cli.ros_tools import Session
from mtmb_ros.cli.topic import hz_report


def test_topic_list_and_info(module_fixture_node):
    out = run_mtmb('topic', 'list', '-t', '--spin-time', DISCOVERY, check=0).stdout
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


def test_topic_echo_without_a_publisher_says_it_waits_and_honours_the_timeout(capsys):
    # With the type: it subscribes, says on stderr that nothing publishes yet, and gives up at the timeout.
    code, out = mtmb_inproc('topic', 'echo', '/nobody_publishes', 'std_msgs/msg/String', '--once', '--timeout', '1.5')
    err = capsys.readouterr().err.splitlines()
    assert code == 1 and out == ''
    assert err == ["mtmb: no publisher on '/nobody_publishes' yet: waiting up to 1.5 s",
                   "mtmb: error: no message on '/nobody_publishes' within 1.5 s"]
    # Without it: it says that it waits for the topic's type, and gives up at the timeout.
    code, out = mtmb_inproc('topic', 'echo', '/nobody_publishes', '--once', '--timeout', '1.5')
    err = capsys.readouterr().err.splitlines()
    assert code == 1 and out == ''
    assert err[0] == "mtmb: topic '/nobody_publishes' is not on the graph yet: waiting up to 1.5 s for its type"
    assert err[1].startswith("mtmb: error: topic '/nobody_publishes' does not appear to be published yet")
    assert len(err) == 2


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


def _start_pub(*args):
    return popen([sys.executable, '-m', 'mtmb_ros.cli.main', 'topic', 'pub', *args],
                 env=ros_test_env(), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                 stdin=subprocess.DEVNULL)


def test_topic_pub_waits_for_a_subscriber_then_reaches_it():
    # The subscriber is created only once the publisher says that it waits: every message still arrives.
    from std_msgs.msg import String
    proc = _start_pub('--times', '3', '-r', '20', '--wait-timeout', '60', '/pub_test', 'std_msgs/msg/String',
                      "{data: 'hi'}")
    got = []
    try:
        first = proc.stdout.readline()
        assert first == 'Waiting for at least 1 matching subscription(s)...\n', (first, proc.stderr.read())
        with Session('_test_sub') as s:
            s.node.create_subscription(String, '/pub_test', lambda m: got.append(m.data), 10)
            done = threading.Event()
            threading.Thread(target=lambda: (proc.wait(), done.set()), daemon=True).start()
            assert s.spin_until(lambda: len(got) >= 3 and done.is_set(), 90.0), got
    finally:
        if proc.poll() is None:
            proc.kill()
        out, err = proc.communicate()
    assert proc.returncode == 0, err
    assert got == ['hi', 'hi', 'hi']
    assert out.startswith('publisher: beginning loop\npublishing #1: std_msgs.msg.String(data=')
    assert out.count('publishing #') == 3


def test_topic_pub_without_a_subscriber_fails_after_its_bounded_wait(capsys):
    code, out = mtmb_inproc('topic', 'pub', '--once', '--wait-timeout', '0.5', '/nobody_listens',
                            'std_msgs/msg/String', "{data: 'x'}")
    assert code == 1
    assert out == 'Waiting for at least 1 matching subscription(s)...\n'
    assert capsys.readouterr().err == ("mtmb: error: 0 of 1 matching subscription(s) on '/nobody_listens' after "
                                       '0.5 s: nothing published (-w 0 publishes without waiting)\n')
