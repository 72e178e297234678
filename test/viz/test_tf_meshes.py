"""The robot for a viewer (no ROS): its transform tree against MuJoCo's bodies, its triangles, their CDR bytes."""

import math
import struct

import mujoco
import numpy as np
import pytest

from mtmb_ros.robot.faults import AMPUTATED, Fault, FaultSet, PASSIVE
from mtmb_ros.sim.simulator import half_sitting_state, SimConfig, Simulator
from mtmb_ros.viz import markers as mk
from mtmb_ros.viz.mesh_cdr import mesh_array
from mtmb_ros.viz.meshes import read_stl, robot_items, TRIANGLES
from mtmb_ros.viz.tf_tree import TfTree

AMPUTATION = FaultSet((Fault('leg_right_2_joint', PASSIVE), Fault('leg_right_4_joint', AMPUTATED)))


def _sim(faults=None):
    sim = Simulator(SimConfig(), faults)
    st = half_sitting_state(sim.desc)
    st.q = st.q + 0.2 * np.sin(np.arange(len(st.q)))       # not a symmetric pose
    st.base_qpos[3:7] = [math.cos(0.2), 0.1, 0.05, math.sin(0.2)]
    st.base_qpos[3:7] /= np.linalg.norm(st.base_qpos[3:7])
    sim.load(st)
    sim.step()          # MuJoCo's xpos now lag qpos by a substep: the tree is the kinematics of qpos
    return sim


def _world(edges, values):
    out = {mk.FRAME: (np.zeros(3), np.array([1.0, 0, 0, 0]))}
    todo = dict(zip([c for _, c in edges], zip([p for p, _ in edges], values)))
    while todo:
        for child, (parent, v) in list(todo.items()):
            if parent in out:
                pp, pq = out[parent]
                p, q = np.zeros(3), np.zeros(4)
                mujoco.mju_rotVecQuat(p, v[:3], pq)
                mujoco.mju_mulQuat(q, pq, v[3:])
                out[child] = (pp + p, q)
                del todo[child]
    return out


@pytest.mark.parametrize('faults', [None, AMPUTATION])
def test_the_tree_composes_to_mujocos_body_poses(faults):
    sim = _sim(faults)
    m, d = sim.model, sim.data
    tree = TfTree(m)
    before = {k: np.copy(getattr(d, k)) for k in ('qpos', 'xpos', 'xquat', 'time')}
    moving = tree.transforms(d)
    assert all(np.array_equal(getattr(d, k), v) for k, v in before.items())
    ref = mujoco.MjData(m)
    ref.qpos[:] = d.qpos
    mujoco.mj_kinematics(m, ref)
    world = _world(tree.edges + tree.static_edges, list(moving) + list(tree.static()))
    robot = {m.body(b).name for b in range(1, m.nbody)} - {'wall_body'}
    assert set(world) == robot | {mk.FRAME}
    for name in robot:
        b = m.body(name).id
        assert np.abs(world[name][0] - ref.xpos[b]).max() < 1e-12, name
        assert np.abs(world[name][1] - ref.xquat[b]).max() < 1e-12, name
    assert tree.edges[0] == (mk.FRAME, 'base_link')
    n_moving = 33 if faults is None else 33 - 3            # the free joint and the 32 revolute joints
    assert len(tree.edges) == n_moving and len(set(c for _, c in tree.edges + tree.static_edges)) == len(robot)
    if faults is not None:
        assert not {'leg_right_4_link', 'leg_right_5_link', 'leg_right_6_link'} & set(world)


def test_stl_files_binary_and_ascii(tmp_path):
    tri = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1], [1, 1, 1], [2, 0, 1]], dtype=np.float32)
    binary = tmp_path / 'b.stl'
    body = b''.join(struct.pack('<3f', 0, 0, 1) + tri[3 * i:3 * i + 3].tobytes() + b'\0\0' for i in range(2))
    binary.write_bytes(b'solid-looking header'.ljust(80, b' ') + struct.pack('<I', 2) + body)
    assert np.array_equal(read_stl(str(binary)), tri)
    ascii_ = tmp_path / 'a.stl'
    facets = ''.join('facet normal 0 0 1\nouter loop\n' + ''.join(f'vertex {x} {y} {z}\n' for x, y, z in
                     tri[3 * i:3 * i + 3]) + 'endloop\nendfacet\n' for i in range(2))
    ascii_.write_text(f'solid t\n{facets}endsolid t\n')
    assert np.array_equal(read_stl(str(ascii_)), tri)
    (tmp_path / 'x.stl').write_text('nothing')
    with pytest.raises(ValueError, match='not an STL'):
        read_stl(str(tmp_path / 'x.stl'))


def test_the_robot_items_carry_the_scaled_triangles_and_an_amputation_removes_links():
    sim = _sim(AMPUTATION)
    items, missing = robot_items(sim.model)
    vis = mk.robot_visuals()
    assert {vis[i].link for i in missing} == {'leg_right_4_link', 'leg_right_5_link', 'leg_right_6_link'}
    assert len(items) + len(missing) == len(vis) == 52
    by = {it.link: it for it in items}
    torso = by['torso_2_link']
    assert torso.shape == TRIANGLES and np.array_equal(torso.points, read_stl(vis[torso.id].mesh))
    arm = by['arm_right_1_link']            # the left arm's mesh, mirrored in y: its winding is reversed
    ref = read_stl(vis[arm.id].mesh) * [1, -1, 1]
    assert np.array_equal(arm.points, ref.reshape(-1, 3, 3)[:, [0, 2, 1]].reshape(-1, 3))
    assert by['imu_link'].shape == mk.CUBE and by['imu_link'].points is None


def test_the_cdr_bytes_decode_in_rclpy_and_rosbags_as_the_items():
    from rclpy.serialization import deserialize_message
    from rosbags.typesys import get_typestore, Stores
    from visualization_msgs.msg import Marker, MarkerArray
    items, missing = robot_items(_sim(AMPUTATION).model)
    data = mesh_array(items, missing, 4_500_000_001)
    msg = deserialize_message(data, MarkerArray)
    other = get_typestore(Stores.ROS2_JAZZY).deserialize_cdr(data, 'visualization_msgs/msg/MarkerArray')
    assert len(msg.markers) == len(other.markers) == 52
    for m, i in zip(msg.markers, missing):
        assert (m.ns, m.id, m.action) == ('robot', i, Marker.DELETE)
    for m, o, it in zip(msg.markers[len(missing):], other.markers[len(missing):], items):
        assert (m.ns, m.id, m.action, m.header.frame_id, m.frame_locked) == ('robot', it.id, Marker.ADD, it.link, True)
        assert (m.header.stamp.sec, m.header.stamp.nanosec) == (4, 500_000_001)
        shapes = {'cube': Marker.CUBE, 'cylinder': Marker.CYLINDER}
        assert m.type == (Marker.TRIANGLE_LIST if it.points is not None else shapes[it.shape])
        assert (m.scale.x, m.scale.y, m.scale.z) == it.scale and m.color.a == pytest.approx(it.rgba[3])
        q = m.pose.orientation
        assert (q.w, q.x, q.y, q.z) == it.quat
        if it.points is not None:
            pts = np.array([[p.x, p.y, p.z] for p in m.points])
            assert np.array_equal(pts, it.points)
            assert np.array_equal(np.array([[p.x, p.y, p.z] for p in o.points]), it.points)
