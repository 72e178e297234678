"""Episodes over ROS: real sim_node + wbc_node, started and stopped here, on the test domain."""

import signal
import subprocess
import sys
import time

import pytest
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from ros_session import popen, spin_until_quiet, start_node_process, stop_process_group, wait_for_node
from ros_session import test_env as child_env
from rosgraph_msgs.msg import Clock

from mtmb_interfaces.msg import ContactTargets, ControllerCommand, EpisodeResult, SimStep
from mtmb_interfaces.srv import ResetScenario

from mtmb_ros.config import load_config
from mtmb_ros.experiment.situations import sample_situation
from mtmb_ros.nodes import convert
from mtmb_ros.nodes.episode_client import EpisodeClient, EpisodeError
from mtmb_ros.scenario.episode import Evaluator

RIGHT, BOTH = ContactTargets.HANDS_RIGHT, ContactTargets.HANDS_BOTH


@pytest.fixture(scope='module')
def local():
    """Return the in-process reference: evaluator and situation 3 of seed 0 (saved by (0.0, 1.0))."""
    ev = Evaluator(load_config())
    return ev, sample_situation(3, 0, ev)


def _same(ros, core):
    assert ros.status == core.status
    assert ros.fitness == core.fitness
    assert list(ros.cells) == list(core.cells or ())
    assert ros.right_reached == ('right' in core.reached)
    if 'right' in core.reached:
        assert (ros.right_contact.x, ros.right_contact.z) == core.reached['right']
    assert list(ros.events) == list(core.events)


@pytest.mark.parametrize('worker', ['composed_worker', 'separate_worker'])
def test_ros_episode_gives_the_in_process_result(worker, request, ros_client, local):
    # Across processes the controller answers 16 control periods per sim_step and rolls back at a first
    # touch (the first command touches the wall): still the in-process, step-by-step result.
    ns, _ = request.getfixturevalue(worker)
    node, ex = ros_client
    ev, s = local
    client = EpisodeClient(node, ns)
    client.wait_ready(ex)
    ids = []
    for hands, cmd in ((RIGHT, (0.0, 1.0)), (BOTH, (0.3, 1.0, 0.6, 1.2)), (RIGHT, (-0.5, 1.4))):
        ros = client.run(ex, convert.situation_to_msg(s), hands, cmd)
        core = ev.evaluate(s, convert.HANDS_TO_CORE[hands], cmd)
        _same(ros, core)
        ids.append(ros.episode)
    assert ids[1] == ids[0] + 1 and ids[2] == ids[1] + 1


def test_composed_lockstep_topics_stay_on_the_graph_and_echo_able(composed_worker, ros_client, local):
    # The composed worker delivers the lockstep messages in-process; the topics keep their publisher and
    # subscriber, a monitor still receives them over DDS, and being watched changes no result.
    ns, _ = composed_worker
    node, ex = ros_client
    ev, s = local
    client = EpisodeClient(node, ns)
    client.wait_ready(ex)
    for topic in ('episode_start', 'sim_step', 'controller_command'):
        assert node.count_publishers(f'{ns}/{topic}') == 1 and node.count_subscribers(f'{ns}/{topic}') == 1
    steps, commands = [], []
    # The monitor keeps 1000 messages: with the lockstep's depth of 10, a test process starved by a loaded
    # machine lost 19 steps in a row (a monitor never slows the lockstep, so a slow one misses messages).
    qos = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
    subs = [node.create_subscription(SimStep, f'{ns}/sim_step', lambda m: steps.append((m.episode, m.step)), qos),
            node.create_subscription(ControllerCommand, f'{ns}/controller_command',
                                     lambda m: commands.append((m.episode, m.step)), qos)]
    try:
        end = time.monotonic() + 10
        while any(sub.get_publisher_count() == 0 for sub in subs) and time.monotonic() < end:
            ex.spin_once(timeout_sec=0.05)
        cmd = (0.3, 1.0, 0.6, 1.2)
        # A warm-up episode: the worker may discover the monitor's subscriptions a little after the monitor
        # sees its publishers; it reads the subscriber counts again at each episode start.
        client.run(ex, convert.situation_to_msg(s), BOTH, cmd)
        ros = client.run(ex, convert.situation_to_msg(s), BOTH, cmd)
        spin_until_quiet(ex, lambda: len(steps) + len(commands))
    finally:
        for sub in subs:
            node.destroy_subscription(sub)
    _same(ros, ev.evaluate(s, 'both', cmd))
    steps = [k for e, k in steps if e == ros.episode]        # the measured episode's, not the warm-up's
    commands = [k for e, k in commands if e == ros.episode]
    assert len(steps) > 100 and len(commands) > 100
    assert steps == sorted(steps) and commands == sorted(commands)


def test_clock_advances_in_lockstep_with_the_episode(composed_worker, ros_client, local):
    ns, _ = composed_worker
    node, ex = ros_client
    stamps = []
    sub = node.create_subscription(Clock, f'{ns}/clock', lambda m: stamps.append(m.clock.sec + m.clock.nanosec * 1e-9),
                                   100)
    try:
        client = EpisodeClient(node, ns)
        client.wait_ready(ex)
        end = time.monotonic() + 10
        while sub.get_publisher_count() == 0 and time.monotonic() < end:
            ex.spin_once(timeout_sec=0.05)
        r = client.run(ex, convert.situation_to_msg(local[1]), RIGHT, (0.0, 1.0))
        spin_until_quiet(ex, lambda: len(stamps))
    finally:
        node.destroy_subscription(sub)
    assert r.fitness == 10.0
    assert len(stamps) > 100
    # Simulated time moves only by whole control periods and only forward; the clock stream is published
    # every monitor_every = 10 periods (a monitoring stream may drop a sample on a loaded machine).
    periods = [(t - 4.0) / 0.002 for t in stamps]
    assert all(abs(p - round(p)) < 1e-3 and round(p) % 10 == 0 for p in periods)
    assert all(b > a for a, b in zip(stamps, stamps[1:]))
    assert len(stamps) >= 0.9 * 300                 # 6 s after the fault / (10 x 2 ms)
    assert 9.9 <= stamps[-1] <= 10.0 + 1e-9         # the episode's last period is 10 s (r.fitness above)


# A monitor in a process of its own: it says 'matched' once it sees the sim node's writer, then, given a number n
# on stdin, waits (30 s at most) for n joint_states stamps and prints how many it has.
MONITOR = """
import sys, time, rclpy
from sensor_msgs.msg import JointState
rclpy.init()
node = rclpy.create_node('stalling_monitor')
got = set()
stamp = lambda m: (m.header.stamp.sec, m.header.stamp.nanosec)
sub = node.create_subscription(JointState, sys.argv[1], lambda m: got.add(stamp(m)), 1000)
while sub.get_publisher_count() == 0:
    rclpy.spin_once(node, timeout_sec=0.02)
print('matched', flush=True)
n = int(sys.stdin.readline())
end = time.monotonic() + 30
while len(got) < n and time.monotonic() < end:
    rclpy.spin_once(node, timeout_sec=0.02)
print(len(got), flush=True)
"""


def test_a_monitor_stalled_through_its_first_episode_still_gets_every_joint_state(composed_worker, ros_client, local):
    ns, _ = composed_worker
    node, ex = ros_client
    ev, s = local
    samples = []
    ev.evaluate(s, 'right', (0.0, 1.0), on_step=lambda side: samples.append(side.k) if side.k and side.k % 10 == 0
                else None)
    proc = popen([sys.executable, '-c', MONITOR, f'{ns}/joint_states'], env=child_env(), stdin=subprocess.PIPE,
                 stdout=subprocess.PIPE, text=True)
    try:
        client = EpisodeClient(node, ns)
        client.wait_ready(ex)
        assert proc.stdout.readline().strip() == 'matched'
        end = time.monotonic() + 2.0          # discovery's other half: the sim node's writer learns of the reader
        while time.monotonic() < end:
            ex.spin_once(timeout_sec=0.05)
        # The monitor's process hears nothing while the sim node sends it its first samples (a loaded machine).
        proc.send_signal(signal.SIGSTOP)
        try:
            r = client.run(ex, convert.situation_to_msg(s), RIGHT, (0.0, 1.0))
        finally:
            proc.send_signal(signal.SIGCONT)
        proc.stdin.write(f'{len(samples)}\n')
        proc.stdin.flush()
        got = int(proc.stdout.readline())
    finally:
        stop_process_group(proc)
    # Reliable monitoring holds a whole episode for a reader that fell behind: nothing is lost.
    assert r.fitness == 10.0 and len(samples) > 100
    assert got == len(samples)


def test_bad_requests_get_errors_and_the_node_stays_up(composed_worker, ros_client, local):
    ns, proc = composed_worker
    node, ex = ros_client
    client = EpisodeClient(node, ns)
    client.wait_ready(ex)
    bad = convert.situation_to_msg(local[1])
    bad.wall.distance = float('nan')
    with pytest.raises(EpisodeError, match='finite'):
        client.start(ex, bad, RIGHT, (0.0, 1.0))
    with pytest.raises(EpisodeError, match='hands'):
        client.start(ex, convert.situation_to_msg(local[1]), 7, (0.0, 1.0))
    r = client.run(ex, convert.situation_to_msg(local[1]), RIGHT, (float('nan'), 1.0))
    assert r.status == EpisodeResult.STATUS_INVALID_COMMAND
    reset = node.create_client(ResetScenario, f'{ns}/reset_scenario')
    assert reset.wait_for_service(timeout_sec=10)
    fut = reset.call_async(ResetScenario.Request(situation=bad, hands=RIGHT))
    ex.spin_until_future_complete(fut, timeout_sec=20)
    assert fut.result() is not None and not fut.result().success and 'finite' in fut.result().message
    fut = reset.call_async(ResetScenario.Request(situation=convert.situation_to_msg(local[1]), hands=RIGHT))
    ex.spin_until_future_complete(fut, timeout_sec=20)
    assert fut.result().success and fut.result().sim_time.sec == 4
    assert proc.poll() is None
    assert client.run(ex, convert.situation_to_msg(local[1]), RIGHT, (0.0, 1.0)).fitness == 10.0


SAVED = (0.0, 1.0)     # saved at f_max on situation 3; with max_time 60 s it falls at 39.6 s


def _long_episode(ns, ros_client, local):
    """Run one episode (both nodes then have the situation) and start a 60 s one; return what the test needs.

    The 60 s episode outlasts any kill: on a loaded machine the start's answer can come late, and a 10 s
    episode (a few seconds of wall time here) once ended by itself before the kill.
    """
    node, ex = ros_client
    ev, s = local
    client = EpisodeClient(node, ns)
    client.wait_ready(ex)
    msg = convert.situation_to_msg(s)
    _same(client.run(ex, msg, RIGHT, SAVED), ev.evaluate(s, 'right', SAVED))
    return client, ex, msg, client.start(ex, msg, RIGHT, SAVED, max_time=60.0)


def _restart_controller(ns, procs, client, ex, msg, local):
    """Check that the sim node outlived its controller; start a new one and check its first episode."""
    ev, s = local
    assert procs['sim'].poll() is None
    procs['wbc'] = start_node_process('mtmb_ros.nodes.wbc_node', ns)
    wait_for_node(f'{ns}/wbc_node', timeout=60, proc=procs['wbc'])
    _same(client.run(ex, msg, RIGHT, SAVED), ev.evaluate(s, 'right', SAVED))


def test_killed_controller_gives_worker_timeout_then_a_normal_episode(separate_worker, ros_client, local):
    ns, procs = separate_worker
    client, ex, msg, episode = _long_episode(ns, ros_client, local)
    end = time.monotonic() + 0.3
    while time.monotonic() < end:
        ex.spin_once(timeout_sec=0.01)
    stop_process_group(procs['wbc'], timeout=20.0)           # Ctrl-C mid-episode
    assert procs['wbc'].returncode == 0                      # it exits by itself, not by the SIGKILL after it
    r = client.wait(ex, episode, timeout=30)
    assert r.status == EpisodeResult.STATUS_WORKER_TIMEOUT
    assert 4.0 <= r.fitness < 60.0
    _restart_controller(ns, procs, client, ex, msg, local)


def test_a_killed_controller_is_noticed_and_episodes_are_refused_until_one_answers(separate_worker, ros_client, local):
    # SIGKILL: no goodbye on the graph, the dead controller stays listed until its DDS lease expires. The sim
    # node still refuses at once (it went silent) instead of accepting and waiting for ready_timeout again.
    import os
    import signal
    ns, procs = separate_worker
    client, ex, msg, episode = _long_episode(ns, ros_client, local)
    os.killpg(procs['wbc'].pid, signal.SIGKILL)
    procs['wbc'].wait(timeout=10)
    r = client.wait(ex, episode, timeout=30)
    assert r.status == EpisodeResult.STATUS_WORKER_TIMEOUT
    with pytest.raises(EpisodeError, match='no controller'):
        client.start(ex, msg, RIGHT, SAVED, controller_wait=0.0)
    _restart_controller(ns, procs, client, ex, msg, local)


def test_namespaced_workers_do_not_cross_talk(composed_worker, separate_worker, ros_client, local):
    node, ex = ros_client
    ev, s = local
    (ns0, _), (ns1, _) = composed_worker, separate_worker
    c0, c1 = EpisodeClient(node, ns0), EpisodeClient(node, ns1)
    c0.wait_ready(ex)
    c1.wait_ready(ex)
    msg = convert.situation_to_msg(s)
    e0 = c0.start(ex, msg, RIGHT, (0.0, 1.0))
    e1 = c1.start(ex, msg, RIGHT, (-0.5, 1.4))      # both run at once
    r1, r0 = c1.wait(ex, e1), c0.wait(ex, e0)
    _same(r0, ev.evaluate(s, 'right', (0.0, 1.0)))
    _same(r1, ev.evaluate(s, 'right', (-0.5, 1.4)))


def _set_lookahead(node, ex, ns, value):
    from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
    from rcl_interfaces.srv import SetParameters
    cli = node.create_client(SetParameters, f'{ns}/wbc_node/set_parameters')
    assert cli.wait_for_service(timeout_sec=10)
    p = Parameter(name='lookahead', value=ParameterValue(type=ParameterType.PARAMETER_INTEGER, integer_value=value))
    # wait_for_service sees the request topic matched, not yet the response one: on a loaded machine the first
    # answer can be lost in discovery. Setting a parameter is idempotent, so an unanswered call is sent again.
    for _ in range(3):
        fut = cli.call_async(SetParameters.Request(parameters=[p]))
        ex.spin_until_future_complete(fut, timeout_sec=10)
        if fut.done():
            break
        cli.remove_pending_request(fut)
    node.destroy_client(cli)
    assert fut.done(), f'{ns}/wbc_node/set_parameters did not answer three calls of 10 s'
    return fut.result().results[0]


def test_lookahead_is_a_checked_parameter_and_any_value_gives_the_same_result(separate_worker, ros_client, local):
    ns, procs = separate_worker
    node, ex = ros_client
    ev, s = local
    client = EpisodeClient(node, ns)
    client.wait_ready(ex)
    bad = _set_lookahead(node, ex, ns, -1)
    assert not bad.successful and 'lookahead' in bad.reason
    try:
        for n in (1, 3):
            assert _set_lookahead(node, ex, ns, n).successful
            ros = client.run(ex, convert.situation_to_msg(s), RIGHT, (0.0, 1.0))
            _same(ros, ev.evaluate(s, 'right', (0.0, 1.0)))
    finally:
        assert _set_lookahead(node, ex, ns, 0).successful


def test_a_malformed_controller_command_is_refused_and_the_sim_node_stays_up(separate_worker, ros_client, local):
    # The refusal is the sim node's error log on /rosout (transient local: a late match still gets it); the
    # real controller's answers then run the episode to the in-process result, and no process died.
    from rcl_interfaces.msg import Log
    ns, procs = separate_worker
    node, ex = ros_client
    ev, s = local
    client = EpisodeClient(node, ns)
    client.wait_ready(ex)
    logs = []
    rosout = node.create_subscription(Log, '/rosout', logs.append,
                                      QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE,
                                                 durability=DurabilityPolicy.TRANSIENT_LOCAL))
    pub = node.create_publisher(ControllerCommand, f'{ns}/controller_command',
                                QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE))
    try:
        deadline = time.monotonic() + 20
        while pub.get_subscription_count() < 1:        # matched with the sim node, so that it gets the message
            assert time.monotonic() < deadline
            ex.spin_once(timeout_sec=0.05)
        episode = client.start(ex, convert.situation_to_msg(s), RIGHT, (0.0, 1.0))
        pub.publish(ControllerCommand(episode=episode, step=0, periods=3, ok=True, command=[0.1] * 5,
                                      head_height=[1.0], base_height=[1.0], relaxed_steps=[0]))
        r = client.wait(ex, episode)      # the real controller's answers still run the episode
        _same(r, ev.evaluate(s, 'right', (0.0, 1.0)))
        refusal = f'episode {episode}: malformed controller command: 3 periods, 5 command values'

        def refused():
            return [m for m in logs if m.name == f'{ns.strip("/")}.sim_node' and m.msg.startswith(refusal)]
        deadline = time.monotonic() + 20
        while not refused():
            assert time.monotonic() < deadline, [(m.name, m.msg) for m in logs]
            ex.spin_once(timeout_sec=0.05)
        assert refused()[0].level == Log.ERROR
    finally:
        node.destroy_publisher(pub)
        node.destroy_subscription(rosout)
    assert all(p.poll() is None for p in procs.values())
