"""The viewer's scene markers (no ROS): URDF visuals and their files, poses against MuJoCo's, the frame schedule."""

import math
import os

import mujoco
import numpy as np
import pytest

from mtmb_ros.robot.model import talos_data_dir
from mtmb_ros.scenario.command import hand_targets
from mtmb_ros.sim.scene import Wall
from mtmb_ros.sim.simulator import half_sitting_state, SimConfig, Simulator
from mtmb_ros.viz import markers as mk

WALL = Wall(0.9, 0.3)


def _sim():
    sim = Simulator(SimConfig())
    sim.set_wall(WALL)
    st = half_sitting_state(sim.desc)
    st.q = st.q + 0.2 * np.sin(np.arange(len(st.q)))       # not a symmetric pose
    st.base_qpos[3:7] = [math.cos(0.2), 0.1, 0.05, math.sin(0.2)]
    st.base_qpos[3:7] /= np.linalg.norm(st.base_qpos[3:7])
    sim.load(st)
    return sim


def test_every_visual_of_the_urdf_with_its_file_and_colour():
    vis = mk.robot_visuals()
    # talos_reduced.urdf: 52 visuals on 60 links (the camera frames and the soles have none).
    assert len(vis) == 52 and len({v.link for v in vis}) == 52
    meshes = [v for v in vis if v.shape == mk.MESH]
    assert len(meshes) == 47
    for v in meshes:
        assert os.path.isabs(v.mesh) and os.path.isfile(v.mesh), v
        assert v.mesh.startswith(os.path.join(talos_data_dir(), 'meshes') + os.sep)
    by = {v.link: v for v in vis}
    assert by['torso_2_link'].mesh.endswith('meshes/torso/torso_2.STL')
    assert by['torso_2_link'].rgba == (0.9, 0.9, 0.9, 1.0)                  # the named material LightGrey
    assert by['arm_right_1_link'].scale == (1.0, -1.0, 1.0)                 # mirrored from the left arm
    assert by['imu_link'].shape == mk.CUBE and by['imu_link'].scale == (0.01, 0.01, 0.01)
    assert by['imu_link'].rgba == mk.DEFAULT_RGBA
    ft = by['wrist_right_ft_link']
    assert ft.shape == mk.CYLINDER and ft.scale == pytest.approx((0.045, 0.045, 0.0157))
    assert all(v.pos == (0.0, 0.0, 0.0) and v.quat == mk.IDENTITY for v in vis)
    model = _sim().model
    for v in vis:
        model.body(v.link)          # every link with a visual is a MuJoCo body


def test_mesh_paths_resolve_like_the_description():
    share = os.path.dirname(os.path.dirname(talos_data_dir()))
    uri = 'package://example-robot-data/robots/talos_data/meshes/head/head_1.stl'
    assert mk.resolve_mesh(uri, '/nowhere') == os.path.join(talos_data_dir(), 'meshes', 'head', 'head_1.stl')
    assert mk.resolve_mesh('package://p/a/b.stl', '/x', {'p': '/opt/p'}) == '/opt/p/a/b.stl'
    assert mk.resolve_mesh('file:///abs/m.stl', '/x') == '/abs/m.stl'
    assert mk.resolve_mesh('meshes/m.dae', '/robot/urdf') == '/robot/urdf/meshes/m.dae'
    assert mk.resolve_mesh('/abs/m.stl', '/robot/urdf') == '/abs/m.stl'
    assert os.path.isdir(share)
    with pytest.raises(ValueError, match='unknown package'):
        mk.resolve_mesh('package://nope/m.stl', '/x')


def test_rpy_is_the_urdf_rotation():
    rpy = (0.3, -0.7, 1.9)
    r, p, y = rpy
    rx = np.array([[1, 0, 0], [0, math.cos(r), -math.sin(r)], [0, math.sin(r), math.cos(r)]])
    ry = np.array([[math.cos(p), 0, math.sin(p)], [0, 1, 0], [-math.sin(p), 0, math.cos(p)]])
    rz = np.array([[math.cos(y), -math.sin(y), 0], [math.sin(y), math.cos(y), 0], [0, 0, 1]])
    mat = np.zeros(9)
    mujoco.mju_quat2Mat(mat, np.array(mk.rpy_quat(rpy)))
    assert np.abs(mat.reshape(3, 3) - rz @ ry @ rx).max() < 1e-12
    a, b = np.array(mk.rpy_quat((0.1, 0.2, 0.3))), np.array(mk.rpy_quat((-0.4, 0.5, 0.6)))
    ref = np.zeros(4)
    mujoco.mju_mulQuat(ref, a, b)
    assert np.abs(mk.quat_mul(a, b) - ref).max() < 1e-15


def test_the_scene_is_the_wall_and_the_targets_and_the_simulator_is_not_touched():
    sim = _sim()
    d = sim.data
    scene = mk.SceneMarkers(sim.model)
    targets = hand_targets(WALL, 'both', (0.2, 1.0, 0.5, 1.2), 0.07)
    shown, deleted = scene.items(targets)
    assert deleted == [] and len(shown) == 1 + 2
    before = {k: np.copy(getattr(d, k)) for k in ('qpos', 'xpos', 'xquat', 'geom_xpos', 'qvel', 'time')}
    poses = scene.poses(d, targets)
    assert all(np.array_equal(getattr(d, k), v) for k, v in before.items())
    assert poses.shape == (len(shown), 7)
    wall, right, left = shown
    assert (wall.ns, wall.shape, wall.scale) == (mk.WALL_NS, mk.CUBE, WALL.size)
    assert np.abs(poses[0, :3] - WALL.center).max() < 1e-12 and np.abs(poses[0, 3:] - WALL.quat_wxyz).max() < 1e-12
    assert (right.ns, right.id, left.id, right.shape) == (mk.TARGET_NS, 0, 1, mk.SPHERE)
    assert np.array_equal(poses[1, :3], targets['right']) and np.array_equal(poses[2, :3], targets['left'])
    assert np.array_equal(poses[2, 3:], mk.IDENTITY)


def test_an_unused_target_is_deleted():
    sim = _sim()
    scene = mk.SceneMarkers(sim.model)
    targets = hand_targets(WALL, 'right', (0.2, 1.0), 0.07)
    shown, deleted = scene.items(targets)
    assert [(it.ns, it.id) for it in deleted] == [(mk.TARGET_NS, 1)] and len(shown) == 2
    poses = scene.poses(sim.data, targets)
    assert len(poses) == len(shown) and np.array_equal(poses[-1, :3], targets['right'])


def test_the_timeline_never_goes_back_and_keeps_the_gaps_of_an_episode():
    tl = mk.Timeline()
    tl.begin(4.0, 0.1)
    assert [tl.stamp(t) for t in (4.0, 4.5, 5.0)] == [4.0, 4.5, 5.0]
    tl.begin(4.0, 0.1)                  # the next episode starts at its fault time again
    assert tl.stamp(4.0) == pytest.approx(5.1) and tl.stamp(4.25) == pytest.approx(5.35)
    tl.begin(9.0, 0.1)                  # a later start needs no shift
    assert tl.stamp(9.0) == pytest.approx(9.0 + tl.offset) and tl.offset == pytest.approx(1.1)


@pytest.mark.parametrize('rate', [30.0, 25.0, 7.0, 500.0, 1000.0])
def test_frames_keep_the_rate_of_simulated_time(rate):
    dt, steps = 0.002, 3000          # 6 s
    frames = [0]
    while frames[-1] < steps:
        frames.append(mk.next_frame_step(frames[-1], rate, dt))
    frames = [k for k in frames if k <= steps]
    assert frames == sorted(set(frames))
    per = 1 / (rate * dt)            # control periods per frame
    assert len(frames) == min(int(steps / max(per, 1)) + 1, steps + 1)
    assert all(math.floor(per) <= b - a <= max(math.ceil(per), 1) for a, b in zip(frames, frames[1:]))
    assert mk.next_frame_step(16, 30.0, dt) == 17 and mk.next_frame_step(17, 30.0, dt) == 34
