"""ROS 2 bags in MCAP: round trips, an episode recorded from a real worker, played back, and ``mtmb bag``.

Schemas and round trips need no ROS; the episode is recorded from a composed worker and read back with
mcap_ros2, then played back to a subscriber.
"""

import os
import signal
import subprocess
import sys
import threading
import time

import numpy as np
import pytest

from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message, serialize_message
from ros_session import mtmb_inproc, popen, run_mtmb, spin_until_quiet, stop_process_group
from ros_session import test_env as child_env
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import String

from mtmb_interfaces.msg import ContactTargets, EpisodeResult
from mtmb_ros.bag import mcap_bag
from mtmb_ros.config import load_config
from mtmb_ros.experiment.situations import sample_situation
from mtmb_ros.nodes import convert
from mtmb_ros.nodes.episode_client import EpisodeClient
from mtmb_ros.nodes.sim_node import DESCRIPTION_QOS, LOCKSTEP_QOS, robot_description
from mtmb_ros.scenario.episode import Evaluator


NS = '/w0'
TOPICS = [f'{NS}/{t}' for t in ('joint_states', 'clock', 'episode_result', 'robot_description')]
COMMAND = (-0.75, 0.25)     # situation 0 of seed 0, right hand: the left knee on the floor at 5.034 s (517 periods)


def test_schema_text_and_a_round_trip_without_ros(tmp_path):
    text = mcap_bag.message_definition('mtmb_interfaces/msg/EpisodeStart')
    # rosbag2's layout: the type's own definition, then each type it uses once, after a separator line.
    assert text.startswith('# Simulation node -> controller node')
    deps = [line[5:] for line in text.splitlines() if line.startswith('MSG: ')]
    assert deps == ['mtmb_interfaces/msg/Situation', 'geometry_msgs/msg/Point', 'mtmb_interfaces/msg/Wall',
                    'mtmb_interfaces/msg/Fault', 'geometry_msgs/msg/Pose', 'geometry_msgs/msg/Quaternion']
    assert text.count(mcap_bag.SEPARATOR) == len(deps)
    path = str(tmp_path / 'a.mcap')
    msgs = [JointState(name=['a', 'b'], position=[1.0, 2.5]), JointState(name=['a'], velocity=[-3.0])]
    with mcap_bag.BagWriter(path) as w:
        w.add_topic('/js', 'sensor_msgs/msg/JointState', [{'reliability': 'best_effort', 'depth': 5}])
        w.add_topic('/desc', 'std_msgs/msg/String', [{'durability': 'transient_local', 'depth': 1}])
        for k, m in enumerate(msgs):
            w.write('/js', serialize_message(m), log_time=1000 + k, publish_time=900 + k)
        w.write('/desc', serialize_message(String(data='<robot/>')), log_time=1500)
    info = mcap_bag.info(path)
    assert info['profile'] == 'ros2' and info['messages'] == 3
    assert info['start_ns'] == 1000 and info['end_ns'] == 1500
    topics = {t['topic']: t for t in info['topics']}
    assert topics['/js']['type'] == 'sensor_msgs/msg/JointState' and topics['/js']['count'] == 2
    assert topics['/js']['offered_qos_profiles'][0]['reliability'] == 'best_effort'
    assert topics['/desc']['offered_qos_profiles'][0]['durability'] == 'transient_local'
    decoded = list(mcap_bag.read_decoded(path))
    assert [(t, lt) for t, lt, _ in decoded] == [('/js', 1000), ('/js', 1001), ('/desc', 1500)]
    assert list(decoded[0][2].position) == [1.0, 2.5] and list(decoded[1][2].velocity) == [-3.0]
    assert decoded[2][2].data == '<robot/>'
    raw = list(mcap_bag.read_raw(path))
    assert deserialize_message(raw[1][4], JointState) == msgs[1] and raw[1][3] == 901
    assert 'Topic: /desc' in mcap_bag.format_info(info)
    with pytest.raises(mcap_bag.BagError, match='no definition'):
        mcap_bag.message_definition('nope_msgs/msg/Nothing')


@pytest.fixture(scope='module')
def local():
    ev = Evaluator(load_config())
    return ev, sample_situation(0, 0, ev)


def _expected_joint_states(ev, s, every=10):
    """(stamp, positions) the sim node publishes every ``every`` control periods, from the in-process episode."""
    out = []

    def watch(side):
        if side.k and side.k % every == 0:
            st = side.sim.state()
            out.append((float(side.sim.data.time), np.nan_to_num(st.q, nan=0.0).tolist()))
    result = ev.evaluate(s, 'right', COMMAND, on_step=watch)
    return out, result


def _spin_until(ex, done, timeout, what):
    end = time.monotonic() + timeout
    while not done():
        assert time.monotonic() < end, f'{what() if callable(what) else what} after {timeout} s'
        ex.spin_once(timeout_sec=0.05)


def _stamp(t):
    return t.sec + t.nanosec * 1e-9


@pytest.fixture(scope='module')
def recorded(composed_worker, ros_client, local, tmp_path_factory):
    """Record an episode of the composed worker; return (bag path, what a plain subscriber got, client result)."""
    from mtmb_ros.bag.ros import Recorder
    node, ex = ros_client
    ev, s = local
    path = str(tmp_path_factory.mktemp('bag') / 'episode.mcap')
    seen = {t: [] for t in TOPICS}
    subs = [node.create_subscription(JointState, TOPICS[0], seen[TOPICS[0]].append, 1000),
            node.create_subscription(Clock, TOPICS[1], seen[TOPICS[1]].append, 1000),
            node.create_subscription(EpisodeResult, TOPICS[2], seen[TOPICS[2]].append, LOCKSTEP_QOS),
            node.create_subscription(String, TOPICS[3], seen[TOPICS[3]].append, DESCRIPTION_QOS)]
    writer = mcap_bag.BagWriter(path)
    rec = Recorder(node, writer, TOPICS)
    try:
        client = EpisodeClient(node, NS)
        client.wait_ready(ex)
        _spin_until(ex, lambda: rec.poll() == len(TOPICS), 30, 'topics not all subscribed')
        _spin_until(ex, lambda: all(x.get_publisher_count() for x in subs) and all(
            x.get_publisher_count() for x in rec.subs.values()), 30, 'subscriptions not matched')
        _spin_until(ex, lambda: rec.counts[TOPICS[3]] == 1 and seen[TOPICS[3]], 30, 'no robot_description')
        result = client.run(ex, convert.situation_to_msg(s), ContactTargets.HANDS_RIGHT, COMMAND)
        _spin_until(ex, lambda: rec.counts[TOPICS[2]] == 1 and len(seen[TOPICS[2]]) == 1, 30,
                    'the recorder did not get the episode result')
        # The monitoring samples still queued in this process (a loaded machine leaves its executor behind).
        spin_until_quiet(ex, lambda: sum(rec.counts.values()) + sum(len(x) for x in seen.values()))
    finally:
        rec.close()
        writer.close()
        for x in subs:
            node.destroy_subscription(x)
    return path, seen, result


@pytest.mark.ros
def test_an_episode_recorded_to_a_bag_reads_back_as_published(recorded, local):
    path, seen, result = recorded
    ev, s = local
    expected, core = _expected_joint_states(ev, s)
    assert result.status == core.status == 'fall' and result.fitness == core.fitness == 5.034
    info = mcap_bag.info(path)
    types = {t['topic']: t['type'] for t in info['topics']}
    assert types == {TOPICS[0]: 'sensor_msgs/msg/JointState', TOPICS[1]: 'rosgraph_msgs/msg/Clock',
                     TOPICS[2]: 'mtmb_interfaces/msg/EpisodeResult', TOPICS[3]: 'std_msgs/msg/String'}
    qos = {t['topic']: t['offered_qos_profiles'][0] for t in info['topics']}
    assert qos[TOPICS[3]]['durability'] == 'transient_local' and qos[TOPICS[2]]['reliability'] == 'reliable'
    got = {t: [] for t in TOPICS}
    for topic, _t, msg in mcap_bag.read_decoded(path):     # mcap_ros2's own CDR decoder, no rclpy
        got[topic].append(msg)
    # The episode result: the one published, field by field.
    (r,) = got[TOPICS[2]]
    assert (r.episode, r.status, r.fitness, list(r.command), list(r.events)) == (
        result.episode, result.status, result.fitness, list(result.command), list(result.events))
    # The latched URDF, recorded although it was published before the recorder started.
    (d,) = got[TOPICS[3]]
    assert d.data == robot_description() and d.data.startswith('<?xml') and 'talos' in d.data
    # Joint states: each recorded message is the in-process state at its stamp, bit for bit, and in order.
    exp = dict(expected)
    js = got[TOPICS[0]]
    assert len(js) >= 0.9 * len(expected) and len(expected) == 51        # 511 periods / 10
    for m in js:
        t = _stamp(m.header.stamp)
        key = min(exp, key=lambda k: abs(k - t))
        assert abs(key - t) < 1e-6 and list(m.position) == exp[key]
        assert list(m.name) == list(ev.desc.joint_names)
    assert [_stamp(m.header.stamp) for m in js] == sorted(_stamp(m.header.stamp) for m in js)
    # What the recorder wrote is what a plain subscriber received (both may miss a monitoring sample).
    plain = {round(_stamp(m.header.stamp), 6): list(m.position) for m in seen[TOPICS[0]]}
    common = [m for m in js if round(_stamp(m.header.stamp), 6) in plain]
    assert len(common) >= 0.9 * len(js)
    assert all(list(m.position) == plain[round(_stamp(m.header.stamp), 6)] for m in common)
    clocks = [_stamp(m.clock) for m in got[TOPICS[1]]]
    assert len(clocks) >= 0.9 * len(expected) and all(b > a for a, b in zip(clocks, clocks[1:]))
    assert set(round(c, 6) for c in clocks) <= set(round(t, 6) for t, _ in expected) | {4.0}


@pytest.mark.ros
def test_a_bag_plays_back_to_a_subscriber_with_its_qos_and_clock(recorded, ros_client):
    path, _, _ = recorded
    node, ex = ros_client
    raw = {t: [] for t in TOPICS}
    for topic, _type, log_time, _p, data, _q in mcap_bag.read_raw(path):
        raw[topic].append((log_time, data))
    got = {t: [] for t in TOPICS[:3]}
    clock = []
    subs = [node.create_subscription(cls, t, got[t].append, qos) for cls, t, qos in (
        (JointState, TOPICS[0], 1000), (Clock, TOPICS[1], 1000), (EpisodeResult, TOPICS[2], LOCKSTEP_QOS))]
    subs.append(node.create_subscription(Clock, '/clock', clock.append, 1000))
    proc = popen([sys.executable, '-m', 'mtmb_ros.cli.main', 'bag', 'play', path, '--rate', '4',
                  '--clock', '--wait-for-subscribers', '30', '--topics', *TOPICS[:3]],
                 env=child_env(), start_new_session=True, stdin=subprocess.DEVNULL,
                 stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        _spin_until(ex, lambda: proc.poll() is not None, 120, 'the player did not finish')
        out, err = proc.communicate(timeout=10)
        assert proc.returncode == 0, err
        n = sum(len(raw[t]) for t in TOPICS[:3])
        assert f'Played {n} messages' in out and 'not all acknowledged' not in out
        _spin_until(ex, lambda: all(len(got[t]) == len(raw[t]) for t in got) and len(clock) == n, 30,
                    lambda: f'the played messages did not all arrive ({[len(got[t]) for t in got]} of '
                    f'{[len(raw[t]) for t in got]}, {len(clock)} clock of {n})')
    finally:
        stop_process_group(proc)
        for x in subs:
            node.destroy_subscription(x)
    # The same messages, in order (compared decoded: CDR padding bytes are not part of a message).
    for t, cls in zip(TOPICS[:3], (JointState, Clock, EpisodeResult)):
        assert got[t] == [deserialize_message(d, cls) for _, d in raw[t]]
    # --clock: the bag time of every message, in order, before it.
    log_times = sorted(lt for t in TOPICS[:3] for lt, _ in raw[t])
    assert [m.clock.sec * 1000000000 + m.clock.nanosec for m in clock] == log_times


@pytest.mark.ros
def test_a_transient_local_topic_is_replayed_latched(recorded, ros_client):
    # Played with its recorded QoS (transient local), robot_description reaches a subscriber that joins after it
    # was sent: the late subscriber gets the worker's copy and the player's.
    from mtmb_ros.bag.ros import Player
    path, _, _ = recorded
    node, ex = ros_client
    player = Player(node, path, topics=[TOPICS[3]])
    got = []
    try:
        assert player.play(lambda dt: ex.spin_once(timeout_sec=dt)) == 1
        late = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
        sub = node.create_subscription(String, TOPICS[3], got.append, late)
        _spin_until(ex, lambda: len(got) == 2, 30, 'the late subscriber did not get both latched copies')
        node.destroy_subscription(sub)
    finally:
        for p in player.pubs.values():
            node.destroy_publisher(p)
    assert [m.data for m in got] == [robot_description()] * 2


@pytest.mark.ros
def test_mtmb_bag_record_and_info(module_fixture_node, ros_client, tmp_path):
    ns = module_fixture_node
    node, ex = ros_client
    path = tmp_path / 'chatter'
    exe = os.path.join(os.path.dirname(sys.executable), 'mtmb')
    proc = popen([exe, 'bag', 'record', f'{ns}/chatter', '-o', str(path)], env=child_env(),
                 start_new_session=True, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
                 stderr=subprocess.PIPE, text=True)
    heard = []
    sub = node.create_subscription(String, f'{ns}/chatter', heard.append, 10)
    try:
        lines = []
        while not lines or 'First message on' not in lines[-1]:
            assert proc.poll() is None, 'the recorder stopped'
            lines.append(proc.stdout.readline())       # the test's timeout (or the recorder's death) ends this
        assert lines[1].startswith(f'Subscribed to topic {ns}/chatter (std_msgs/msg/String)'), lines
        first = len(heard)
        _spin_until(ex, lambda: len(heard) >= first + 3, 30, 'the fixture node is silent')
        proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=30)
        assert proc.returncode == 0, err
    finally:
        stop_process_group(proc)
        node.destroy_subscription(sub)
    assert 'Recorded' in out and 'Recorded 0 messages' not in out, out
    r = run_mtmb('bag', 'info', path, check=0)
    assert f'Topic: {ns}/chatter | Type: std_msgs/msg/String' in r.stdout and 'Storage id:        mcap' in r.stdout
    # rosbag2's folder: metadata.yaml beside chatter_0.mcap, which rosbags opens as a folder.
    assert sorted(os.listdir(path)) == ['chatter_0.mcap', 'metadata.yaml']
    from rosbags.rosbag2 import Reader
    with Reader(path) as reader:
        (conn,) = reader.connections
        assert (conn.topic, conn.msgtype, reader.ros_distro) == (f'{ns}/chatter', 'std_msgs/msg/String', 'jazzy')
        assert conn.digest == mcap_bag.type_hash('std_msgs/msg/String') and conn.digest.startswith('RIHS01_')
        assert reader.message_count == conn.msgcount == sum(1 for _ in reader.messages())
    # The MCAP file alone carries the same metadata, in rosbag2's record, and each channel its type hash.
    import yaml
    from mcap.reader import make_reader
    with open(path / 'chatter_0.mcap', 'rb') as f:
        reader = make_reader(f)
        (record,) = [m for m in reader.iter_metadata() if m.name == 'rosbag2']
        (channel,) = reader.get_summary().channels.values()
    with open(path / 'metadata.yaml') as f:
        on_disk = yaml.safe_load(f)['rosbag2_bagfile_information']
    assert yaml.safe_load(record.metadata['serialized_metadata']) == on_disk
    assert record.metadata['ROS_DISTRO'] == 'jazzy' and channel.metadata['topic_type_hash'] == conn.digest
    msgs = [m.data for t, _, m in mcap_bag.read_decoded(str(path / 'chatter_0.mcap'))]
    assert len(msgs) >= 1
    counts = [int(m.split()[-1]) for m in msgs]
    assert all(m.startswith('hello ') for m in msgs) and counts == list(range(counts[0], counts[0] + len(counts)))
    r = run_mtmb('bag', 'info', tmp_path / 'none.mcap')
    assert r.returncode == 1 and 'no such file' in r.stderr
    r = run_mtmb('bag', 'record', '-o', tmp_path / 'x.mcap')
    assert r.returncode == 1 and 'name the topics' in r.stderr
    r = run_mtmb('bag', 'record', 'a', '-o', tmp_path / 'x.mcap')
    assert r.returncode == 1 and '-o names the bag folder' in r.stderr
    r = run_mtmb('bag', 'record', 'a', '-o', path)
    assert r.returncode == 1 and 'exists' in r.stderr


def test_the_recorder_stops_on_sigint_20_times_in_a_row(module_fixture_node, tmp_path):
    # SIGINT at moments spread over its start-up, its subscription and its recording: every time it stops,
    # closes a readable bag and returns 0 (a signal inside the executor's spin once hung its shutdown).
    for i in range(20):
        path = tmp_path / f'stop{i}'
        default = signal.getsignal(signal.SIGINT)

        def interrupt(delay=0.05 * i, default=default):
            end = time.monotonic() + 30
            while signal.getsignal(signal.SIGINT) is default:      # the recorder's handler is installed
                assert time.monotonic() < end
                time.sleep(0.002)
            time.sleep(delay)
            os.kill(os.getpid(), signal.SIGINT)
        t = threading.Thread(target=interrupt)
        t.start()
        code, out = mtmb_inproc('bag', 'record', f'{module_fixture_node}/chatter', '-o', path, '--duration', 30)
        t.join()
        assert code == 0 and 'Recorded' in out, (i, out)
        assert signal.getsignal(signal.SIGINT) is default
        list(mcap_bag.read_raw(str(path / f'stop{i}_0.mcap')))
        assert os.path.exists(path / 'metadata.yaml')
