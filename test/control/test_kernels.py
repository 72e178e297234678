"""The compiled task arithmetic against the numpy and Pinocchio formulas it replaces, on random inputs."""

import numpy as np
import pinocchio as pin
import pytest

from mtmb_ros.config import load_config
from mtmb_ros.control import kernels
from mtmb_ros.control.wbc import WholeBodyController
from mtmb_ros.robot.model import load_description

RNG = np.random.default_rng(7)


def _rotation(axis, angle):
    return pin.exp3(np.asarray(axis, dtype=float) / np.linalg.norm(axis) * angle)


@pytest.mark.parametrize('angle', [0.0, 1e-12, 1e-5, 0.3, 2.0, np.pi - 0.02, np.pi - 1e-3, np.pi - 1e-7])
def test_log3_matches_pinocchio_across_angles(angle):
    for _ in range(20):
        R = _rotation(RNG.normal(size=3), angle)
        out = np.empty(3)
        kernels.log3_into(R, out)
        ref = pin.log3(R)
        # Near pi the sign of the axis is ill-defined: either rotation vector gives R.
        assert np.allclose(out, ref, atol=1e-6) or np.allclose(pin.exp3(out), R, atol=1e-6)


def test_rotation_error_is_the_world_frame_log():
    R_ref, R = _rotation(RNG.normal(size=3), 0.4), _rotation(RNG.normal(size=3), 0.7)
    out = np.empty(3)
    kernels.rotation_error(R_ref, R, out)
    assert np.allclose(out, R_ref @ pin.log3(R_ref.T @ R), atol=1e-12)


@pytest.fixture(scope='module')
def ctl():
    c = WholeBodyController(load_description(), load_config().wbc)
    q = pin.randomConfiguration(c.model, -0.5 * np.ones(c.nq), 0.5 * np.ones(c.nq))
    q[3:7] = pin.Quaternion(*RNG.normal(size=4)).normalized().coeffs()
    c.reset(q)
    c.v[:] = RNG.normal(size=c.nv)
    c._build()
    return c


def test_frame_velocity_is_the_jacobian_times_v(ctl):
    lwa = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
    for task in (*ctl.feet, *ctl.hands):
        J = pin.getFrameJacobian(ctl.model, ctl.data, task.frame, lwa)
        vel = pin.getFrameVelocity(ctl.model, ctl.data, task.frame, lwa).vector
        assert np.allclose(J @ ctl.v, vel, atol=1e-10)


def test_foot_rows_equal_the_se3_formula(ctl):
    lwa, local = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED, pin.ReferenceFrame.LOCAL
    m, d = ctl.model, ctl.data
    for foot in ctl.feet:
        J = pin.getFrameJacobian(m, d, foot.frame, lwa)
        pose = d.oMf[foot.frame]
        vel = pin.getFrameVelocity(m, d, foot.frame, lwa).vector
        acc = pin.getFrameClassicalAcceleration(m, d, foot.frame, lwa).vector
        e = np.concatenate([pose.translation - foot._p, foot._R @ pin.log3(foot._R.T @ pose.rotation)])
        a = -foot._kd * vel - acc - foot.kp * e
        assert np.allclose(foot._A, J, atol=0) and np.allclose(foot._lb, a, atol=1e-9)
        assert np.array_equal(foot._lb, foot._ub)
        J_local = pin.getFrameJacobian(m, d, foot.frame, local)
        assert np.allclose(foot._JcT, J_local.T @ foot._G, atol=1e-10)


def test_free_hand_rows_equal_the_position_formula(ctl):
    lwa = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
    m, d = ctl.model, ctl.data
    for hand in ctl.hands:
        J = pin.getFrameJacobian(m, d, hand.frame, lwa)
        vel = pin.getFrameVelocity(m, d, hand.frame, lwa).linear
        acc = pin.getFrameClassicalAcceleration(m, d, hand.frame, lwa).linear
        a = -hand.kp * (d.oMf[hand.frame].translation - hand.ref) - hand._kd * (vel - hand.vref) + hand.aref - acc
        assert np.allclose(hand._J, hand._w * J[:3], atol=1e-12)
        assert np.allclose(hand._r, hand._w * a, atol=1e-8)
        assert np.allclose(hand._JcT, J[:3].T @ hand._R, atol=1e-12)


def test_frame_kinematics_equal_pinocchios_getters(ctl):
    # The Jacobian bit for bit (the same products and sums), the drift to rounding (another association).
    from mtmb_ros.control.tasks import Frame
    lwa = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
    m, d = ctl.model, ctl.data
    frames = [Frame(m, d, t.frame) for t in (*ctl.feet, *ctl.hands, ctl.torso)]
    for _ in range(20):
        q = pin.randomConfiguration(m, -np.ones(m.nq), np.ones(m.nq))
        q[3:7] = pin.Quaternion(*RNG.normal(size=4)).normalized().coeffs()
        pin.computeAllTerms(m, d, q, RNG.normal(size=m.nv))
        pin.updateFramePlacements(m, d)
        for fr, task in zip(frames, (*ctl.feet, *ctl.hands, ctl.torso)):
            fr.update()
            acc = pin.getFrameClassicalAcceleration(m, d, task.frame, lwa).vector
            assert np.array_equal(fr.J, pin.getFrameJacobian(m, d, task.frame, lwa))
            assert np.allclose(fr.drift, acc, rtol=1e-13, atol=1e-13 * np.abs(acc).max())
            assert np.array_equal(fr.p, d.oMf[task.frame].translation)     # views follow the data
    ctl._build()                                   # the fixture's state back for the tests below


def test_the_one_call_foot_and_hand_kernels_equal_their_parts_bit_for_bit(ctl):
    v = ctl.v
    for foot in ctl.feet:
        fr = foot._frame
        fr.update()
        J, p, R, acc = fr.J.copy(), fr.p, fr.R, fr.drift.copy()
        one, two = [(np.empty_like(foot._JcT), np.empty(6), np.empty((6, J.shape[1])), np.empty(6), np.empty(6))
                    for _ in range(2)]
        views = (*fr.views[:3], R, *fr.views[3:7], np.empty_like(J), np.empty(6))
        kernels.foot_rows(*views, foot._G, one[0], foot._p, foot._R, v, foot.kp, foot._kd, *one[1:])
        kernels.local_wrench_map(J, R, foot._G, two[0])
        kernels.rigid_rows(J, p, R, foot._p, foot._R, v, acc, foot.kp, foot._kd, *two[1:])
        assert all(np.array_equal(a, b) for a, b in zip(one, two))
        assert np.array_equal(views[-2], J) and np.array_equal(views[-1], acc)
    for hand in ctl.hands:
        fr = hand._frame
        fr.update()
        J, acc = fr.J.copy(), fr.drift.copy()
        one, two = [(np.empty_like(hand._JcT), np.empty((3, J.shape[1])), np.empty(3)) for _ in range(2)]
        args = (hand.ref, v, hand.vref, hand.aref)
        gains = (hand.kp, hand._kd, hand._w)
        kernels.point_hand_rows(*fr.views[:7], np.empty_like(J), np.empty(6), hand._R, one[0], *args, *gains,
                                one[1], one[2])
        kernels.point_force_map(J, hand._R, two[0])
        kernels.position_task(J, fr.p, *args, acc, *gains, two[1], two[2])
        assert all(np.array_equal(a, b) for a, b in zip(one, two))


def test_momentum_rows_equal_the_centroidal_map_formula(ctl):
    d2 = ctl.model.createData()
    pin.computeCentroidalMapTimeVariation(ctl.model, d2, ctl.q, ctl.v)
    mom = ctl.momentum
    assert np.allclose(mom._J, mom._w * d2.Ag[3:5], atol=1e-12)
    r = mom._w * (-mom.kp * (d2.Ag[3:5] @ ctl.v) - d2.dAg[3:5] @ ctl.v)
    assert np.allclose(mom._r, r, rtol=1e-10, atol=1e-9)


def test_dynamics_limits_and_posture_equal_their_numpy_formulas(ctl):
    M = ctl.data.M.copy()
    M = np.triu(M) + np.triu(M, 1).T
    dyn = ctl.dynamics
    assert np.allclose(dyn._A, M[:6], atol=0) and np.allclose(dyn._Af, -ctl.qp.JcT[:6], atol=0)
    assert np.allclose(dyn._lb, -ctl.data.nle[:6], atol=0) and np.array_equal(dyn._lb, dyn._ub)
    lim, c = ctl.limits, ctl.cfg
    qa, va = ctl.q[7:], ctl.v[6:]
    vlo, vhi = (-lim._vmax - va) / c.dt, (lim._vmax - va) / c.dt
    lo = np.maximum(2 * (lim._qlo - qa - c.limit_horizon * va) / c.limit_horizon ** 2, vlo)
    hi = np.minimum(2 * (lim._qhi - qa - c.limit_horizon * va) / c.limit_horizon ** 2, vhi)
    assert np.allclose(lim._lb, np.minimum(lo, hi), rtol=1e-12)
    assert np.allclose(lim._ub, np.maximum(hi, lo), rtol=1e-12)
    post = ctl.posture
    g = post.weights * (post.kp * (qa - post.ref) + post._kd * va)
    assert np.allclose(post._g, g, rtol=1e-12, atol=1e-12)


def test_gather_scale_and_bounds():
    M = RNG.normal(size=(4, 5))
    rows, cols = np.array([0, 3, 2]), np.array([1, 4, 0])
    scale = np.array([2.0, 0.5, -1.0])
    out = np.empty(3)
    s = kernels.gather(M, rows, cols, scale, out)
    assert np.allclose(out, M[rows, cols] * scale) and np.isclose(s, out.sum())
    lb, ub = np.array([-np.inf, 1.0, np.nan]), np.array([2.0, np.inf, 3.0])
    lo, hi = np.empty(3), np.empty(3)
    assert kernels.scale_bounds(lb, ub, np.full(3, 2.0), 1e30, lo, hi)          # the NaN is reported
    assert lo[0] == -1e30 and hi[1] == 1e30 and lo[1] == 2.0 and hi[0] == 4.0
    assert not kernels.scale_bounds(lb[:2], ub[:2], np.ones(2), 1e30, lo[:2], hi[:2])
