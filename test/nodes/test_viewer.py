"""The sim node's viewer over ROS: a reset and two episodes recorded by ``mtmb bag record``, read back by rosbags.

A composed worker runs with ``viewer_rate:=30``. The recorder's bag folder is opened with rosbags (an
independent reader, not the project's); each ``tf`` frame, composed from ``world``, and the scene's markers are
checked against the bodies of the in-process episode at the frame's simulated time, computed here with
MuJoCo's own kinematics; the mesh markers carry their triangles; no path of this machine is in the bag. With
the parameter set to 0 the next episode publishes nothing.
"""

import os
import signal
import subprocess
import sys
import threading
import time

import numpy as np
import pytest
from ros_session import popen, start_node_process, stop_process_group, wait_for_node
from ros_session import test_env as child_env
from visualization_msgs.msg import Marker, MarkerArray

from mtmb_interfaces.msg import ContactTargets
from mtmb_interfaces.srv import ResetScenario
from mtmb_ros.config import load_config
from mtmb_ros.experiment.situations import sample_situation
from mtmb_ros.nodes import convert
from mtmb_ros.nodes.episode_client import EpisodeClient
from mtmb_ros.nodes.viewer import VIEWER_QOS
from mtmb_ros.scenario.episode import Evaluator
from mtmb_ros.viz.markers import robot_visuals

NS = '/wv'
TOPIC = f'{NS}/markers'
TOPICS = [TOPIC] + [f'{NS}/{x}' for x in ('tf', 'tf_static', 'robot_meshes')]
RATE = 30
COMMAND = (-0.75, 0.25)     # situation 0 of seed 0, right hand: a fall at 5.034 s (517 control periods)
TOL = 1e-6


@pytest.fixture(scope='module')
def viewer_worker():
    """Start a composed worker in /wv with the viewer on (an integer rate: the parameter takes 30 or 30.0)."""
    proc = start_node_process('mtmb_ros.nodes.worker', NS, '-p', f'viewer_rate:={RATE}')
    try:
        wait_for_node(f'{NS}/sim_node', timeout=60.0, proc=proc)
        wait_for_node(f'{NS}/wbc_node', timeout=60.0, proc=proc)
        yield proc
    finally:
        stop_process_group(proc)


@pytest.fixture(scope='module')
def local():
    ev = Evaluator(load_config())
    return ev, sample_situation(0, 0, ev)


def _reference(ev, s):
    """Return {time: (body name -> (pos, quat)), (wall pos, wall quat)} at the fault and after every period."""
    import mujoco
    out = {}

    def watch(side):
        m, d = side.sim.model, side.sim.data
        k = mujoco.MjData(m)
        k.qpos[:], k.mocap_pos[:], k.mocap_quat[:] = d.qpos, d.mocap_pos, d.mocap_quat
        mujoco.mj_kinematics(m, k)
        bodies = {m.body(b).name: (k.xpos[b].copy(), k.xquat[b].copy()) for b in range(m.nbody)}
        wall = m.geom('wall').id
        quat = np.zeros(4)
        mujoco.mju_mat2Quat(quat, k.geom_xmat[wall])
        out[float(d.time)] = (bodies, (k.geom_xpos[wall].copy(), quat))
    result = ev.evaluate(s, 'right', COMMAND, on_step=watch)
    return out, result


def _spin(ex, done, timeout, what):
    end = time.monotonic() + timeout
    while not done():
        assert time.monotonic() < end, f'{what} after {timeout} s'
        ex.spin_once(timeout_sec=0.05)


def _set_viewer_rate(node, ex, value):
    from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
    from rcl_interfaces.srv import SetParameters
    cli = node.create_client(SetParameters, f'{NS}/sim_node/set_parameters')
    assert cli.wait_for_service(timeout_sec=10)
    p = Parameter(name='viewer_rate', value=ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=value))
    for _ in range(3):      # an answer can be lost in discovery; setting a parameter is idempotent
        fut = cli.call_async(SetParameters.Request(parameters=[p]))
        ex.spin_until_future_complete(fut, timeout_sec=10)
        if fut.done():
            break
        cli.remove_pending_request(fut)
    node.destroy_client(cli)
    assert fut.done(), 'set_parameters did not answer'
    return fut.result().results[0]


def _read_bag(path):
    """Return [(topic, type, log time, message)] of the bag folder, read with rosbags only, in log-time order."""
    from rosbags.rosbag2 import Reader
    from rosbags.typesys import get_typestore, Stores
    store = get_typestore(Stores.ROS2_JAZZY)
    with Reader(path) as reader:
        return [(c.topic, c.msgtype, t, store.deserialize_cdr(raw, c.msgtype))
                for c, t, raw in reader.messages()]


def _stamp(m):
    return m.header.stamp.sec + m.header.stamp.nanosec * 1e-9


def _sim_time(frames_of_episode, fault_time):
    """Return the viewer offset of an episode: its first frame is at its fault time."""
    return _stamp(frames_of_episode[0].markers[0]) - fault_time


@pytest.fixture(scope='module')
def recorded(viewer_worker, ros_client, local, tmp_path_factory):
    """Record a reset and an episode with the viewer on, then an episode with it off; return what was seen."""
    node, ex = ros_client
    ev, s = local
    path = str(tmp_path_factory.mktemp('viewer') / 'viewed')
    plain = []
    sub = node.create_subscription(MarkerArray, TOPIC, plain.append, VIEWER_QOS)
    rec = popen([sys.executable, '-m', 'mtmb_ros.cli.main', 'bag', 'record', *TOPICS, '-o', path],
                env=child_env(), stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    lines = []
    reader = threading.Thread(target=lambda: lines.extend(iter(rec.stdout.readline, '')), daemon=True)
    reader.start()
    reset = node.create_client(ResetScenario, f'{NS}/reset_scenario')
    try:
        client = EpisodeClient(node, NS)
        client.wait_ready(ex)
        msg = convert.situation_to_msg(s)
        # A reset publishes one frame to whoever subscribes: repeated until the recorder and the plain
        # subscription both have one, both are matched for the episode.
        end = time.monotonic() + 60
        while not (plain and all(any(f'First message on {x}' in y for y in lines) for x in TOPICS)):
            assert time.monotonic() < end and rec.poll() is None, f'no reset frame reached both: {lines}'
            fut = reset.call_async(ResetScenario.Request(situation=msg, hands=ContactTargets.HANDS_RIGHT))
            ex.spin_until_future_complete(fut, timeout_sec=10)
            assert fut.done() and fut.result().success, fut.result()
            t = time.monotonic() + 0.5
            while time.monotonic() < t:
                ex.spin_once(timeout_sec=0.05)
        on = client.run(ex, msg, ContactTargets.HANDS_RIGHT, COMMAND)
        again = client.run(ex, msg, ContactTargets.HANDS_RIGHT, COMMAND)
        want = 2 * _frames_of(round((on.fitness - s.fault_time) / ev.cfg.sim.control_dt), ev.cfg.sim.control_dt)
        _spin(ex, lambda: len([m for m in plain if _is_episode_frame(m)]) >= want, 30, 'not every frame came')
        assert _set_viewer_rate(node, ex, -1.0).successful is False
        assert _set_viewer_rate(node, ex, 0.0).successful
        seen = len(plain)
        off = client.run(ex, msg, ContactTargets.HANDS_RIGHT, COMMAND)
        t = time.monotonic() + 1.0
        while time.monotonic() < t:
            ex.spin_once(timeout_sec=0.05)
        after_off = len(plain) - seen
        rec.send_signal(signal.SIGINT)      # the recorder closes the bag and exits
        rec.wait(timeout=30)
        reader.join(timeout=10)
        assert rec.returncode == 0, rec.stderr.read()
    finally:
        stop_process_group(rec)
        node.destroy_subscription(sub)
        node.destroy_client(reset)
    assert (again.status, again.fitness) == (on.status, on.fitness)
    return path, plain, on, off, after_off


def _frames_of(steps, dt):
    """Return the frames of an episode of ``steps`` control periods: those of the viewer's cadence, then the end."""
    from mtmb_ros.viz.markers import next_frame_step
    k, frames = -1, []
    while True:
        k = next_frame_step(k, RATE, dt) if frames else 0
        if k > steps:
            break
        frames.append(k)
    return len(frames) + (frames[-1] != steps)


def _is_episode_frame(m):
    """Say whether a frame is an episode's (it shows the right hand's target) rather than a reset's (no target)."""
    return any(x.ns == 'targets' and x.id == 0 and x.action == Marker.ADD for x in m.markers)


def _poses(m):
    return [(x.ns, x.id, x.pose.position.x, x.pose.position.y, x.pose.position.z, x.pose.orientation.w,
             x.pose.orientation.x, x.pose.orientation.y, x.pose.orientation.z) for x in m.markers]


def _compose(a, b):
    """Return the pose a * b of two (pos, quat wxyz) poses."""
    import mujoco
    p = np.zeros(3)
    mujoco.mju_rotVecQuat(p, np.asarray(b[0], float), np.asarray(a[1], float))
    q = np.zeros(4)
    mujoco.mju_mulQuat(q, np.asarray(a[1], float), np.asarray(b[1], float))
    return np.asarray(a[0]) + p, q


def _world_poses(edges):
    """Return {frame: world pose} of {child: (parent, pos, quat)} edges rooted at ``world``."""
    out = {'world': (np.zeros(3), np.array([1.0, 0, 0, 0]))}

    def pose(frame):
        if frame not in out:
            parent, p, q = edges[frame]
            out[frame] = _compose(pose(parent), (p, q))
        return out[frame]
    for child in edges:
        pose(child)
    return out


def _edges(msg):
    return {ts.child_frame_id: (ts.header.frame_id, [ts.transform.translation.x, ts.transform.translation.y,
                                                     ts.transform.translation.z],
                                [ts.transform.rotation.w, ts.transform.rotation.x, ts.transform.rotation.y,
                                 ts.transform.rotation.z]) for ts in msg.transforms}


@pytest.mark.ros
def test_the_recorded_transforms_and_markers_are_the_bodies_of_the_episode_at_their_stamps(recorded, local):
    path, plain, on, _off, _ = recorded
    ev, s = local
    ref, core = _reference(ev, s)
    assert (on.status, on.fitness) == (core.status, core.fitness) == ('fall', 5.034)
    got = _read_bag(path)
    assert {topic: typ for topic, typ, _, _ in got} == {
        TOPIC: 'visualization_msgs/msg/MarkerArray', f'{NS}/tf': 'tf2_msgs/msg/TFMessage',
        f'{NS}/tf_static': 'tf2_msgs/msg/TFMessage', f'{NS}/robot_meshes': 'visualization_msgs/msg/MarkerArray'}
    scene = [m for topic, _, _, m in got if topic == TOPIC]
    tfs = [m for topic, _, _, m in got if topic == f'{NS}/tf']
    statics = [m for topic, _, _, m in got if topic == f'{NS}/tf_static']
    frames = [m for m in scene if _is_episode_frame(m)]
    resets = [m for m in scene if not _is_episode_frame(m)]
    assert resets and scene[len(resets) - 1] is resets[-1]        # the reset frames came first
    # What the recorder wrote of the episodes is what the plain subscription received, frame for frame.
    assert [_poses(m) for m in frames] == [_poses(m) for m in plain if _is_episode_frame(m)]
    # One frame at the fault, then one every 1/30 s of simulated time (steps of 17 or 16 periods), and the end
    # (unless the cadence's last frame is the end); the stamps never go back: the second episode starts 1/30 s
    # after the first one's last frame.
    n = _frames_of(round((on.fitness - s.fault_time) / ev.cfg.sim.control_dt), ev.cfg.sim.control_dt)
    assert len(frames) == 2 * n and len(tfs) == len(scene)
    stamps = [_stamp(m.markers[0]) for m in scene]
    assert np.all(np.diff(stamps) > 0) and [_stamp(m.transforms[0]) for m in tfs] == stamps
    episodes = [frames[:n], frames[n:]]
    offsets = [_sim_time(e, s.fault_time) for e in episodes]
    assert abs(offsets[1] - offsets[0] - (on.fitness - s.fault_time + 1 / RATE)) < TOL
    for e, off in zip(episodes, offsets):
        gaps = np.diff([_stamp(f.markers[0]) for f in e])
        assert np.all(gaps[:-1] < 1 / RATE + 0.002 + TOL) and np.all(gaps[:-1] > 1 / RATE - 0.002)
        assert abs(_stamp(e[-1].markers[0]) - off - on.fitness) < TOL
    # The transforms: world -> base_link and the 32 joints per frame, the 27 fixed joints once (all 60 links).
    assert len(statics) >= 1 and len(_edges(statics[-1])) == 27
    static = _edges(statics[-1])
    sc = ev.cfg.scenario
    target = s.wall.to_world(COMMAND[0], COMMAND[1], sc.target_offset)
    checked = 0
    for f, tf in zip(scene, tfs):
        if not _is_episode_frame(f):
            continue
        off = offsets[0] if f in episodes[0] else offsets[1]
        t = _stamp(f.markers[0]) - off
        key = min(ref, key=lambda k: abs(k - t))
        assert abs(key - t) < TOL
        bodies, (wall_pos, wall_quat) = ref[key]
        moving = _edges(tf)
        assert len(moving) == 33 and not set(moving) & set(static)
        world = _world_poses({**static, **moving})
        assert set(world) == set(bodies) - {'wall_body'}
        for name, (pos, quat) in world.items():
            assert np.abs(pos - bodies[name][0]).max() < TOL, (t, name)
            assert np.abs(quat - bodies[name][1]).max() < TOL, (t, name)
        by = {(m.ns, m.id): m for m in f.markers}
        assert set(by) == {('wall', 0), ('targets', 0), ('targets', 1)}
        assert by[('targets', 1)].action == Marker.DELETE       # the left hand has no target in this task
        assert all(m.header.frame_id == 'world' for m in f.markers)
        w = by[('wall', 0)]
        assert w.type == Marker.CUBE and (w.scale.x, w.scale.y, w.scale.z) == s.wall.size
        p, q = w.pose.position, w.pose.orientation
        assert np.abs(np.array([p.x, p.y, p.z]) - wall_pos).max() < TOL
        assert np.abs(np.array([p.x, p.y, p.z]) - s.wall.center).max() < TOL
        assert np.abs(np.array([q.w, q.x, q.y, q.z]) - wall_quat).max() < TOL
        g = by[('targets', 0)]
        assert g.type == Marker.SPHERE and g.action == Marker.ADD
        assert np.abs(np.array([g.pose.position.x, g.pose.position.y, g.pose.position.z]) - target).max() < TOL
        checked += 1
    assert checked == 2 * n
    # The reset frames: the robot at the fault time, with no hand target.
    for m in resets:
        assert {(x.ns, x.id) for x in m.markers if x.action == Marker.DELETE} == {('targets', 0), ('targets', 1)}


@pytest.mark.ros
def test_the_bag_carries_the_meshes_and_no_path_of_this_machine(recorded):
    from rosbags.rosbag2 import Reader
    from mtmb_ros.viz.meshes import read_stl
    path = recorded[0]
    got = _read_bag(path)
    meshes = [m for topic, _, _, m in got if topic == f'{NS}/robot_meshes']
    assert len(meshes) == 1         # transient local, sent again only for another set of links
    visuals = robot_visuals()
    markers = meshes[0].markers
    assert sorted(m.id for m in markers) == list(range(len(visuals)))
    frames = set(_world_poses({**_edges([m for t, _, _, m in got if t.endswith('/tf_static')][-1]),
                               **_edges([m for t, _, _, m in got if t.endswith('/tf')][-1])}))
    for m in markers:
        v = visuals[m.id]
        assert m.frame_locked and m.header.frame_id == v.link and v.link in frames and m.mesh_resource == ''
        if v.shape == 'mesh':
            pts = m.points.reshape(-1, 3) if isinstance(m.points, np.ndarray) else np.array(
                [[p.x, p.y, p.z] for p in m.points])
            assert m.type == Marker.TRIANGLE_LIST and len(pts) % 3 == 0
            ref = read_stl(v.mesh) * np.array(v.scale)
            if np.prod(v.scale) < 0:
                ref = ref.reshape(-1, 3, 3)[:, [0, 2, 1]].reshape(-1, 3)
            assert np.array_equal(pts, ref), v.link
        else:
            assert (m.scale.x, m.scale.y, m.scale.z) == v.scale
    here = [os.path.dirname(os.path.abspath(__file__)), sys.prefix, os.path.realpath(sys.prefix), path,
            os.path.expanduser('~')]
    needles = [p.encode() for p in here] + [b'file://']
    with Reader(path) as reader:
        texts = [c.msgdef.data.encode() for c in reader.connections]
        blobs = [raw for _c, _t, raw in reader.messages()]
    with open(os.path.join(path, 'metadata.yaml'), 'rb') as f:
        texts.append(f.read())
    assert blobs and not [n for n in needles for b in blobs + texts if n in b]


@pytest.mark.ros
def test_with_the_viewer_off_nothing_is_published(recorded):
    _path, _plain, on, off, after_off = recorded
    assert (off.status, off.fitness) == (on.status, on.fitness)     # the same episode, the viewer changes nothing
    assert list(off.events) == list(on.events)
    assert after_off == 0


def test_the_array_of_an_episode_deletes_first_and_a_frame_writes_only_stamps_and_poses():
    from mtmb_ros.nodes.viewer import marker_array, set_frame
    from mtmb_ros.viz import markers as mk
    shown = [mk.Item('targets', 0, mk.SPHERE, (0.06,) * 3, (0.0, 1.0, 0.0, 1.0)),
             mk.Item('wall', 0, mk.CUBE, (5.0, 0.05, 2.0), (0.5, 0.5, 1.0, 0.5))]
    deleted = [mk.Item('targets', 1, mk.SPHERE, (0.06,) * 3, (0.0, 1.0, 0.0, 1.0))]
    msg = marker_array(shown, deleted)
    d, a, w = msg.markers
    assert (d.ns, d.id, d.action) == ('targets', 1, Marker.DELETE)
    assert (a.type, a.action, a.scale.y) == (Marker.SPHERE, Marker.ADD, 0.06)
    assert (w.type, w.mesh_resource, w.scale.x) == (Marker.CUBE, '', 5.0)
    assert all(m.header.frame_id == 'world' for m in msg.markers)
    poses = np.array([[1, 2, 3, 1, 0, 0, 0], [4, 5, 6, 0, 0, 0, 1]], dtype=float)
    assert set_frame(msg, 1, poses, 4.034) is msg
    assert all((m.header.stamp.sec, m.header.stamp.nanosec) == (4, 34_000_000) for m in msg.markers)
    assert (a.pose.position.z, a.pose.orientation.w, w.pose.position.x, w.pose.orientation.z) == (3, 1, 4, 1)
    with pytest.raises(ValueError, match='1 poses for 2'):
        set_frame(msg, 1, poses[:1], 4.0)
