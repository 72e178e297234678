"""Talos description: sizes, joint maps by name, and frame conventions shared by MuJoCo and Pinocchio."""

import mujoco
import numpy as np
import pinocchio as pin

from mtmb_ros.robot.model import build_mj_spec, build_pin_model, half_sitting_pin, HAND_FRAMES, load_description
from mtmb_ros.sim.simulator import pin_to_robot_state, SimConfig, Simulator


def test_sizes_match_talos_reduced():
    desc = load_description()
    assert desc.n_joints == 32
    m = build_mj_spec(desc).compile()
    assert (m.nq, m.nv, m.nu) == (39, 38, 32)
    pm = build_pin_model(desc)
    assert (pm.nq, pm.nv) == (39, 38)
    assert np.allclose(desc.armature, 0.1)


def test_mesh_assets_have_unique_names():
    desc = load_description()
    # torso/base_link.STL and gripper/base_link.STL must not collapse into one mesh.
    assert 'torso__base_link_collision.STL' in desc.mesh_assets
    assert 'gripper__base_link_collision.STL' in desc.mesh_assets


def test_pinocchio_and_mujoco_agree_on_hand_positions():
    """Same half-sitting pose on both sides: hand frames coincide (joint maps and quaternion order)."""
    desc = load_description()
    pm = build_pin_model(desc)
    pd = pm.createData()
    q = half_sitting_pin(pm, desc)
    # Turn the base so that a quaternion-order mistake would show.
    q[3:7] = pin.Quaternion(pin.utils.rpyToMatrix(0.1, -0.05, 0.3)).coeffs()
    pin.framesForwardKinematics(pm, pd, q)

    class _Ctl:   # the minimal controller view pin_to_robot_state needs
        pass
    ctl = _Ctl()
    ctl.q = q
    ctl.n = desc.n_joints
    ctl.q_idx = np.array([pm.joints[pm.getJointId(n)].idx_q for n in desc.joint_names])
    sim = Simulator(SimConfig())
    sim.load(pin_to_robot_state(ctl, 0.0))
    for hand, frame in HAND_FRAMES.items():
        p_pin = pd.oMf[pm.getFrameId(frame)].translation
        assert np.allclose(sim.hand_position(hand), p_pin, atol=1e-9), hand


def test_half_sitting_has_only_foot_contacts():
    """SRDF excludes are applied: at half-sitting the only contacts are the eight foot corners."""
    desc = load_description()
    sim = Simulator(SimConfig())
    pm = build_pin_model(desc)
    q = half_sitting_pin(pm, desc)

    class _Ctl:
        pass
    ctl = _Ctl()
    ctl.q, ctl.n = q, desc.n_joints
    ctl.q_idx = np.array([pm.joints[pm.getJointId(n)].idx_q for n in desc.joint_names])
    sim.load(pin_to_robot_state(ctl, 0.0))
    for _ in range(50):
        sim.step()
    bodies = {sim.model.body(sim.model.geom_bodyid[g]).name for g in sim.data.contact.geom[:, 1]}
    assert bodies == {'leg_left_6_link', 'leg_right_6_link'}
    assert sim.data.ncon == 8
    assert mujoco.mjtIntegrator(sim.model.opt.integrator) == mujoco.mjtIntegrator.mjINT_IMPLICITFAST
