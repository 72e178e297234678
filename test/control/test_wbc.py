"""Whole-body controller on the simulated Talos: standing, reaching, backends, bad input."""

import numpy as np
import pytest

from mtmb_ros.config import load_config
from mtmb_ros.control.wbc import WbcConfig, WholeBodyController
from mtmb_ros.robot.faults import FaultSet
from mtmb_ros.scenario.episode import Evaluator
from mtmb_ros.scenario.min_jerk import min_jerk
from mtmb_ros.scenario.result import TIMEOUT
from mtmb_ros.scenario.situation import Situation
from mtmb_ros.sim import simulator as simmod
from mtmb_ros.sim.scene import Wall


@pytest.fixture(scope='module')
def ev():
    return Evaluator(load_config())


#: The default wall of these tests (frozen: one instance serves every call).
WALL = Wall(1.0, 0.0)


def _start(ev, wall=WALL):
    sim = ev.simulator(None)
    sim.set_wall(wall)
    ev.ctl.reset(ev.q_start)
    sim.load(simmod.pin_to_robot_state(ev.ctl, 0.0))
    return sim


def test_unperturbed_talos_stands_10_s(ev):
    sim = _start(ev)
    z0 = sim.base_height
    for _ in range(int(10.0 / ev.cfg.sim.control_dt)):
        assert ev._control(sim)
        code, right, left = sim.contact_event()
        assert code == simmod.OK and not (right or left)
    assert abs(sim.base_height - z0) < 0.02
    assert simmod.height_mismatch(sim, ev.ctl) < 0.02


def test_right_hand_reach_ends_within_2_cm_of_its_target(ev):
    sim = _start(ev)
    p0 = ev.ctl.hand_position('right')
    target = p0 + np.array([0.15, -0.1, 0.15])
    dt = ev.cfg.sim.control_dt
    for k in range(int(2.0 / dt)):
        ev.ctl.set_hand_target('right', *min_jerk(p0, target, 1.0, k * dt))
        assert ev._control(sim)
    assert np.linalg.norm(sim.hand_position('right') - target) < 0.02
    assert np.linalg.norm(ev.ctl.hand_position('right') - target) < 0.005


def test_undamaged_robot_with_its_hand_on_a_wall_stands_to_f_max(ev):
    s = Situation(0, 0, np.array([0.1, 0.0, 0.0]), np.zeros(3), Wall(0.6, 0.0), FaultSet())
    r = ev.evaluate(s, 'right', (0.1, 1.0))
    assert r.status == TIMEOUT and r.fitness == 10.0
    assert 'right' in r.reached


def test_osqp_and_proxqp_give_the_same_step(ev):
    ctls = [WholeBodyController(ev.desc, WbcConfig(backend=b)) for b in ('osqp', 'proxqp')]
    for c in ctls:
        c.reset(ev.q_start)
        c.set_hand_target('right', c.hand_position('right') + [0.1, -0.1, 0.1])
        assert c.step()
    a, b = ctls[0].dv, ctls[1].dv
    assert np.linalg.norm(a - b) < 1e-2 * max(np.linalg.norm(a), 1.0)


def test_closed_loop_step_needs_a_measured_state(ev):
    c = WholeBodyController(ev.desc, WbcConfig(open_loop=False))
    c.reset(ev.q_start)
    with pytest.raises(ValueError, match='measured state'):
        c.step()
    assert c.step(ev.q_start, np.zeros(c.nv))
    assert np.all(np.abs(c.torques()) <= ev.desc.effort + 1e-6)


def test_an_infeasible_qp_reports_failure_instead_of_raising(ev):
    cfg = WbcConfig(foot_fmin=5000.0, foot_fmax=6000.0, relax_on_failure=False,
                    torque_limits=True)   # the torques cannot do it
    c = WholeBodyController(ev.desc, cfg)
    c.reset(ev.q_start)
    q0 = c.q.copy()
    assert c.step() is False
    assert np.array_equal(c.q, q0)


def test_relaxing_the_limits_recovers_a_torque_infeasible_qp_and_is_counted(ev):
    c = WholeBodyController(ev.desc, WbcConfig(foot_fmin=5000.0, foot_fmax=6000.0, torque_limits=True))
    c.reset(ev.q_start)
    assert c.step() is True
    assert c.relaxed_steps == 1


def test_torque_limit_rows_are_in_the_qp_in_closed_loop_only_unless_set(ev):
    rows = {}
    for open_loop, limits in ((True, None), (False, None), (True, True), (False, False)):
        c = WholeBodyController(ev.desc, WbcConfig(open_loop=open_loop, torque_limits=limits))
        rows[open_loop, limits] = (c.torque_rows, c.m_rows)
    assert rows[True, None][0] is False and rows[False, None][0] is True
    assert rows[True, True][0] is True and rows[False, False][0] is False
    assert rows[False, None][1] - rows[True, None][1] == ev.desc.n_joints
    with pytest.raises(ValueError, match='torque_limits'):
        WbcConfig(torque_limits='yes').validate()


def test_without_torque_rows_the_torques_still_satisfy_the_dynamics(ev):
    # tau = M_a dv + h_a - J_a' f: the same torques the torque rows would have bounded.
    c = WholeBodyController(ev.desc, WbcConfig(torque_limits=False))
    c.reset(ev.q_start)
    c.set_hand_target('right', c.hand_position('right') + [0.1, -0.1, 0.1])
    assert c.step()
    x = c.solution
    nv, nc = c.nv, c.nv + c.nf
    M = np.triu(c.data.M) + np.triu(c.data.M, 1).T
    expected = M[6:] @ x[:nv] - c.qp.JcT[6:] @ x[nv:nc] + c.data.nle[6:]
    assert np.allclose(c.torques(), expected[c.v_idx - 6])
    base = M[:6] @ x[:nv] + c.data.nle[:6] - c.qp.JcT[:6] @ x[nv:nc]
    # The unactuated rows hold to OSQP's termination criterion, eps_abs + eps_rel * |row scale| (the settings in
    # use: 1e-4 and 1e-3 by default).
    st = c.solver._prob._solver.get_settings()
    assert np.abs(base).max() < st.eps_abs + st.eps_rel * np.abs(c.data.nle[:6]).max()


def test_a_nan_state_fails_the_step_without_raising(ev):
    c = WholeBodyController(ev.desc, WbcConfig())
    c.reset(ev.q_start)
    c.q[10] = np.nan
    assert c.step() is False


def test_a_contact_switch_restarts_the_qp_cold_and_a_rollback_replays_exactly(ev):
    ctl = ev.ctl
    ctl.reset(ev.q_start)
    target = ctl.hand_position('right') + np.array([0.1, -0.1, 0.1])
    ctl.set_hand_target('right', target)
    for _ in range(5):
        assert ctl.step()
    assert ctl.solver._prob is not None                 # warm: OSQP kept between steps
    cp = ctl.checkpoint()
    ctl.set_hand_contact('right', [0.0, 1.0, 0.0])
    assert ctl.solver._prob is None                     # cold after the switch
    with pytest.raises(ValueError, match='contact switch'):
        ctl.rollback(cp)
    # Steps computed ahead, then a rollback before a switch: the same as switching at once.
    ctl.reset(ev.q_start)
    ctl.set_hand_target('right', target)
    for _ in range(5):
        assert ctl.step()
    cp = ctl.checkpoint()
    for _ in range(3):
        assert ctl.step()
    ctl.set_hand_target('right', target + 0.05)          # what the speculative steps changed
    ctl.rollback(cp)
    ctl.set_hand_contact('right', [0.0, 1.0, 0.0])
    assert ctl.step()
    ahead = ctl.q.copy()
    ctl.reset(ev.q_start)
    ctl.set_hand_target('right', target)
    for _ in range(5):
        assert ctl.step()
    ctl.set_hand_contact('right', [0.0, 1.0, 0.0])
    assert ctl.step()
    assert np.array_equal(ctl.q, ahead)


def _rotation_error(ctl, hand, R_ref):
    import pinocchio as pin
    fid = ctl.hands[('right', 'left').index(hand)].frame
    return float(np.linalg.norm(pin.log3(R_ref.T @ ctl.data.oMf[fid].rotation)))


def test_oriented_hands_hold_the_start_orientation_then_the_contact_pose(ev):
    oriented = Evaluator(load_config(overrides={'controller': {'hand_orientation_weight': 1000.0}}))
    assert oriented.ctl.qp.task_rows.count('hand_rot') == 6 and ev.ctl.qp.task_rows.count('hand_rot') == 0
    errors = {}
    for name, e in (('position only', ev), ('oriented', oriented)):
        ctl = e.ctl
        ctl.reset(e.q_start)
        R0 = ctl.data.oMf[ctl.hands[0].frame].rotation.copy()
        p0 = ctl.hand_position('right')
        target = p0 + np.array([0.2, -0.3, 0.3])                # D-Reflex's box: a large reach
        dt = e.cfg.sim.control_dt
        for k in range(int(2.0 / dt)):
            ctl.set_hand_target('right', *min_jerk(p0, target, 1.5, k * dt))
            assert ctl.step()
        errors[name] = _rotation_error(ctl, 'right', R0)
        assert np.linalg.norm(ctl.hand_position('right') - target) < 0.01      # the position task still holds
    assert errors['oriented'] < 0.02 < errors['position only'], errors
    # In contact, the orientation at the switch is held (D-Reflex's 6-D contact at the touching pose).
    ctl = oriented.ctl
    R1 = ctl.data.oMf[ctl.hands[0].frame].rotation.copy()
    ctl.set_hand_contact('right', [0.0, 1.0, 0.0])
    assert np.allclose(ctl.hands[0].contact_rot_ref, R1, atol=1e-9)
    for _ in range(200):
        ctl.set_hand_target('left', ctl.hand_position('left') + np.array([0.0, 0.0, 0.001]))
        assert ctl.step()
    assert _rotation_error(ctl, 'right', R1) < 0.01
    # A snapshot carries the orientation references.
    snap = ctl.get_state()
    ctl.reset(oriented.q_start)
    ctl.set_state(snap)
    assert np.array_equal(ctl.hands[0].contact_rot_ref, snap['hand_rot_ref'][0][1])


def test_a_rigid_hand_contact_holds_the_hand_in_6d_and_pushes_with_every_corner():
    rigid = Evaluator(load_config(overrides={'controller': {'hand_contact_type': 'rigid'}}))
    ctl = rigid.ctl
    rows = ctl.qp.rows['hand_contact/right']
    ctl.reset(rigid.q_start)
    assert ctl.step()
    assert np.isneginf(ctl.lb[rows]).all() and np.isposinf(ctl.ub[rows]).all()     # free: no motion rows
    fid = ctl.hands[0].frame
    p1, R1 = ctl.hand_position('right'), ctl.data.oMf[fid].rotation.copy()
    ctl.set_hand_contact('right', [0.0, 1.0, 0.0])
    f = ctl.qp.cols['hand_forces/right']
    for _ in range(300):
        ctl.set_hand_target('left', ctl.hand_position('left') + np.array([0.0, 0.0, 0.001]))
        assert ctl.step()
        assert np.array_equal(ctl.lb[rows], ctl.ub[rows])                            # equalities in contact
        normals = ctl.solution[f][2::3]
        # Every corner pushes its share of fmin, to OSQP's accuracy (ADMM, relative tolerance 1e-3 of |A x|).
        assert (normals >= 0.98 * ctl.cfg.hand_fmin / 4).all()
    assert np.linalg.norm(ctl.hand_position('right') - p1) < 1e-3
    assert _rotation_error(ctl, 'right', R1) < 1e-3
    with pytest.raises(ValueError, match='hand_contact_type'):
        load_config(overrides={'controller': {'hand_contact_type': 'glue'}})


def test_a_reflex_contact_turns_the_hand_to_d_reflex_world_orientation():
    # D-Reflex sets its reflex contact's orientation to roll -1.57 in the world (R = Rx Ry Rz); the left hand
    # gets the mirror image in y.
    from mtmb_ros.control.tasks import rotation_xyz as reflex_rotation
    cfg = {'hand_contact': 'reflex', 'hand_contact_type': 'rigid', 'hand_reflex_rpy': [-1.57, 0.0, 0.0]}
    e = Evaluator(load_config(overrides={'controller': cfg}))
    ctl = e.ctl
    R = ctl.reflex_rotation('right')
    assert np.allclose(R, [[1, 0, 0], [0, np.cos(-1.57), np.sin(1.57)], [0, np.sin(-1.57), np.cos(-1.57)]])
    assert np.allclose(ctl.reflex_rotation('left'), reflex_rotation([1.57, 0.0, 0.0]))
    assert np.allclose(reflex_rotation([0.1, 0.2, 0.3]), reflex_rotation([0.1, 0, 0]) @ reflex_rotation([0, 0.2, 0])
                       @ reflex_rotation([0, 0, 0.3]))
    ctl.reset(e.q_start)
    assert ctl.step()
    # From D-Reflex's start posture that orientation is a 144 degree turn of the gripper (the same frame in
    # D-Reflex's URDF); the controller turns the hand toward a given orientation (here a 0.4 rad one).
    assert 2.4 < _rotation_error(ctl, 'right', R) < 2.6
    p1 = ctl.hand_position('right')
    goal = ctl.data.oMf[ctl.hands[0].frame].rotation @ reflex_rotation([0.4, 0.0, 0.0])
    ctl.set_hand_contact('right', [0.0, 1.0, 0.0], ref=p1, rot=goal)
    assert np.array_equal(ctl.hands[0].contact_rot_ref, goal)
    assert abs(_rotation_error(ctl, 'right', goal) - 0.4) < 1e-6
    for _ in range(750):
        assert ctl.step()
    assert _rotation_error(ctl, 'right', goal) < 0.02
    assert np.linalg.norm(ctl.hand_position('right') - p1) < 0.01
    # Unset, a reflex contact keeps the hand's orientation at the switch (as before the setting existed).
    assert Evaluator(load_config(overrides={'controller': {'hand_contact': 'reflex'}})).ctl.reflex_rotation(
        'right') is None


@pytest.mark.parametrize('cfg, match', [
    ({'hand_reflex_rpy': [-1.57, 0.0, 0.0]}, 'needs hand_contact: reflex'),
    ({'hand_contact': 'reflex', 'hand_reflex_rpy': [-1.57, 0.0, 0.0]}, 'rigid or oriented'),
    ({'hand_contact': 'reflex', 'hand_contact_type': 'rigid', 'hand_reflex_rpy': [1.0, 2.0]}, '3 finite'),
    ({'hand_contact': 'reflex', 'hand_contact_type': 'rigid', 'hand_reflex_rpy': [1.0, 'x', 0.0]}, '3 finite'),
    ({'hand_contact': 'reflex', 'hand_contact_type': 'rigid', 'hand_reflex_rpy': [True, 0.0, 0.0]}, '3 finite'),
    ({'hand_contact': 'reflex', 'hand_contact_type': 'rigid', 'hand_reflex_rpy': [1.0, float('nan'), 0.0]},
     '3 finite'),
])
def test_a_bad_reflex_orientation_is_a_clear_error(cfg, match):
    with pytest.raises(ValueError, match=match):
        load_config(overrides={'controller': cfg})


def test_the_drifts_the_tasks_read_are_those_of_a_zero_acceleration_pass(ev):
    # The build makes no kinematics pass of its own at zero acceleration: computeAllTerms' accelerations are
    # the drifts and the momentum's rate derives from them; both equal the explicit pass's bit for bit.
    import pinocchio as pin
    ctl = ev.ctl
    rng = np.random.default_rng(3)
    ctl.reset(ev.q_start, rng.normal(scale=0.5, size=ctl.nv))
    ctl._build()
    ref = ctl.model.createData()
    pin.computeCentroidalMomentumTimeVariation(ctl.model, ref, ctl.q, ctl.v, np.zeros(ctl.nv))
    assert all(np.array_equal(ctl.data.a[j].vector, ref.a[j].vector) for j in range(ctl.model.njoints))
    assert np.array_equal(ctl.data.dhg.vector, ref.dhg.vector) and np.array_equal(ctl.data.hg.vector, ref.hg.vector)
    assert np.abs(ctl.data.dhg.vector).max() > 0.0       # a moving robot: the drifts are not trivially zero
