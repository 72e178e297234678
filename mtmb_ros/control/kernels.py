"""The arithmetic of the controller's tasks and constraints, compiled (numba): one call per task and step.

A control step runs a dozen tasks, each a few dozen flops on 3- to 6-vectors and rows of 38-column Jacobians;
as numpy calls each costs about a microsecond of dispatch for nanoseconds of work. Here each task's whole update
is one compiled function, which also derives its frame's Jacobian and drift from the model's data (Pinocchio's
getters cost a microsecond a frame): the Python side passes views of that data and of the QP (see :mod:`.tasks`).
The functions write their outputs in place (no Python object is made per call). Compiled code is cached next to
this file (``cache=True``), so a process pays the compilation once per installation.
"""

import math

from numba import njit
import numpy as np

_SMALL = 1e-8           # below this rotation angle, log3's Taylor series (pinocchio's threshold order)


@njit(cache=True)
def log3_into(R: np.ndarray, out: np.ndarray) -> None:
    """Write into ``out`` the rotation vector of rotation matrix ``R`` (pinocchio's ``log3``)."""
    tr = R[0, 0] + R[1, 1] + R[2, 2]
    c = min(max(0.5 * (tr - 1.0), -1.0), 1.0)
    theta = math.acos(c)
    if theta < math.pi - 1e-2:
        t = 0.5 * (theta / math.sin(theta) if theta > _SMALL else 1.0 + theta * theta / 6.0)
        out[0] = t * (R[2, 1] - R[1, 2])
        out[1] = t * (R[0, 2] - R[2, 0])
        out[2] = t * (R[1, 0] - R[0, 1])
        return
    # Near pi the antisymmetric part vanishes: the axis from the diagonal, its signs from the off-diagonal.
    s = 1.0 / (1.0 - c)
    for i in range(3):
        v = max((R[i, i] - c) * s, 0.0)
        out[i] = theta * math.sqrt(v)
    if R[2, 1] - R[1, 2] < 0.0:
        out[0] = -out[0]
    if R[0, 2] - R[2, 0] < 0.0:
        out[1] = -out[1]
    if R[1, 0] - R[0, 1] < 0.0:
        out[2] = -out[2]


@njit(cache=True)
def rotation_error(R_ref: np.ndarray, R: np.ndarray, out: np.ndarray) -> None:
    """Write ``R_ref log3(R_ref' R)`` (the world-frame orientation error) into ``out``."""
    M = np.empty((3, 3))
    for i in range(3):
        for j in range(3):
            M[i, j] = R_ref[0, i] * R[0, j] + R_ref[1, i] * R[1, j] + R_ref[2, i] * R[2, j]
    w = np.empty(3)
    log3_into(M, w)
    for i in range(3):
        out[i] = R_ref[i, 0] * w[0] + R_ref[i, 1] * w[1] + R_ref[i, 2] * w[2]


@njit(cache=True)
def _row_dot(J: np.ndarray, i: int, v: np.ndarray) -> float:
    s = 0.0
    for k in range(J.shape[1]):
        s += J[i, k] * v[k]
    return s


@njit(cache=True)
def frame_kinematics(Jw: np.ndarray, cols: np.ndarray, p: np.ndarray, Ri: np.ndarray, t: np.ndarray, vi: np.ndarray,
                     ai: np.ndarray, J6: np.ndarray, drift: np.ndarray) -> None:
    """Write a frame's Jacobian and classical acceleration (local world-aligned), as Pinocchio's getters would.

    From the model's data after the step's kinematics: ``Jw`` the joints' Jacobians (world frame), ``cols``
    the columns of the frame's support, ``p`` the frame's position, ``Ri``, ``vi``, ``ai`` its parent joint's
    rotation, velocity and acceleration (joint frame), ``t`` the frame's offset in the joint. The Jacobian's
    linear rows are taken at ``p`` (``v_O - p x w``), the drift is ``Ri (a + alpha x t) + w x v_p``.
    """
    J6[:] = 0.0
    for c in range(cols.shape[0]):
        k = cols[c]
        w0, w1, w2 = Jw[3, k], Jw[4, k], Jw[5, k]
        J6[0, k] = Jw[0, k] - (p[1] * w2 - p[2] * w1)
        J6[1, k] = Jw[1, k] - (p[2] * w0 - p[0] * w2)
        J6[2, k] = Jw[2, k] - (p[0] * w1 - p[1] * w0)
        J6[3, k] = w0
        J6[4, k] = w1
        J6[5, k] = w2
    v0 = vi[0] + (vi[4] * t[2] - vi[5] * t[1])          # the frame's velocity and acceleration in the joint's axes
    v1 = vi[1] + (vi[5] * t[0] - vi[3] * t[2])
    v2 = vi[2] + (vi[3] * t[1] - vi[4] * t[0])
    a0 = ai[0] + (ai[4] * t[2] - ai[5] * t[1])
    a1 = ai[1] + (ai[5] * t[0] - ai[3] * t[2])
    a2 = ai[2] + (ai[3] * t[1] - ai[4] * t[0])
    w = np.empty(3)
    vp = np.empty(3)
    for i in range(3):
        vp[i] = Ri[i, 0] * v0 + Ri[i, 1] * v1 + Ri[i, 2] * v2
        w[i] = Ri[i, 0] * vi[3] + Ri[i, 1] * vi[4] + Ri[i, 2] * vi[5]
        drift[i] = Ri[i, 0] * a0 + Ri[i, 1] * a1 + Ri[i, 2] * a2
        drift[3 + i] = Ri[i, 0] * ai[3] + Ri[i, 1] * ai[4] + Ri[i, 2] * ai[5]
    drift[0] += w[1] * vp[2] - w[2] * vp[1]
    drift[1] += w[2] * vp[0] - w[0] * vp[2]
    drift[2] += w[0] * vp[1] - w[1] * vp[0]


@njit(cache=True)
def rigid_rows(J6: np.ndarray, p: np.ndarray, R: np.ndarray, p_ref: np.ndarray, R_ref: np.ndarray, v: np.ndarray,
               drift: np.ndarray, kp: float, kd: float, e: np.ndarray, A_out: np.ndarray, lb_out: np.ndarray,
               ub_out: np.ndarray) -> None:
    """Write a rigid 6-D contact's equality rows ``J dv = -kp e - kd J v - dJ v`` (``e`` out: the pose error).

    ``p``, ``R`` are the frame's pose, ``J6`` its Jacobian and ``drift`` its classical acceleration at zero
    joint acceleration, both in world-aligned axes.
    """
    for i in range(3):
        e[i] = p[i] - p_ref[i]
    rotation_error(R_ref, R, e[3:])
    for i in range(6):
        lb_out[i] = -kd * _row_dot(J6, i, v) - drift[i] - kp * e[i]
        ub_out[i] = lb_out[i]
        for k in range(J6.shape[1]):
            A_out[i, k] = J6[i, k]


@njit(cache=True)
def local_wrench_map(J6: np.ndarray, R: np.ndarray, G: np.ndarray, JcT_out: np.ndarray) -> None:
    """``JcT = J_local' G`` with ``J_local = diag(R', R') J6``, ``R`` the frame's rotation (forces in its axes)."""
    n = J6.shape[1]
    RG = np.zeros((6, G.shape[1]))
    for b in range(2):                     # J_local' G = J6' diag(R, R) G
        for i in range(3):
            for c in range(G.shape[1]):
                s = 0.0
                for j in range(3):
                    s += R[i, j] * G[3 * b + j, c]
                RG[3 * b + i, c] = s
    for k in range(n):
        for c in range(G.shape[1]):
            s = 0.0
            for i in range(6):
                s += J6[i, k] * RG[i, c]
            JcT_out[k, c] = s


@njit(cache=True)
def point_force_map(J6: np.ndarray, R: np.ndarray, JcT_out: np.ndarray) -> None:
    """``JcT = J6[:3]' R``: a point force expressed in the contact frame ``R`` (columns tangent, up, normal)."""
    for k in range(J6.shape[1]):
        for c in range(3):
            JcT_out[k, c] = J6[0, k] * R[0, c] + J6[1, k] * R[1, c] + J6[2, k] * R[2, c]


@njit(cache=True)
def position_task(J6: np.ndarray, p: np.ndarray, ref: np.ndarray, v: np.ndarray, vref: np.ndarray, aref: np.ndarray,
                  drift: np.ndarray, kp: float, kd: float, w: float, J_out: np.ndarray, r_out: np.ndarray) -> None:
    """Weighted position rows ``w J`` and ``w (-kp (p - ref) - kd (J v - vref) + aref - dJ v)``."""
    for i in range(3):
        vel = _row_dot(J6, i, v)
        r_out[i] = w * (-kp * (p[i] - ref[i]) - kd * (vel - vref[i]) + aref[i] - drift[i])
        for k in range(J6.shape[1]):
            J_out[i, k] = w * J6[i, k]


@njit(cache=True)
def foot_rows(Jw: np.ndarray, cols: np.ndarray, p: np.ndarray, R: np.ndarray, Ri: np.ndarray, t: np.ndarray,
              vi: np.ndarray, ai: np.ndarray, J6: np.ndarray, drift: np.ndarray, G: np.ndarray, JcT_out: np.ndarray,
              p_ref: np.ndarray, R_ref: np.ndarray, v: np.ndarray, kp: float, kd: float, e: np.ndarray,
              A_out: np.ndarray, lb_out: np.ndarray, ub_out: np.ndarray) -> None:
    """Write a sole's step in one call: ``frame_kinematics``, ``local_wrench_map``, ``rigid_rows``.

    One call costs less than its parts' calls: arguments are unboxed once, and no Pinocchio getter runs.
    """
    frame_kinematics(Jw, cols, p, Ri, t, vi, ai, J6, drift)
    local_wrench_map(J6, R, G, JcT_out)
    rigid_rows(J6, p, R, p_ref, R_ref, v, drift, kp, kd, e, A_out, lb_out, ub_out)


@njit(cache=True)
def point_hand_rows(Jw: np.ndarray, cols: np.ndarray, p: np.ndarray, Ri: np.ndarray, t: np.ndarray, vi: np.ndarray,
                    ai: np.ndarray, J6: np.ndarray, drift: np.ndarray, Rc: np.ndarray, JcT_out: np.ndarray,
                    ref: np.ndarray, v: np.ndarray, vref: np.ndarray, aref: np.ndarray, kp: float, kd: float,
                    w: float, J_out: np.ndarray, r_out: np.ndarray) -> None:
    """Write a point-contact hand's step in one call: ``frame_kinematics``, ``point_force_map``, ``position_task``."""
    frame_kinematics(Jw, cols, p, Ri, t, vi, ai, J6, drift)
    point_force_map(J6, Rc, JcT_out)
    position_task(J6, p, ref, v, vref, aref, drift, kp, kd, w, J_out, r_out)


@njit(cache=True)
def orientation_task(J6: np.ndarray, R_ref: np.ndarray, R: np.ndarray, v: np.ndarray, drift: np.ndarray, kp: float,
                     kd: float, w: float, J_out: np.ndarray, r_out: np.ndarray) -> None:
    """Weighted orientation rows ``w J_rot`` and ``w (-kp e - kd J_rot v - dJ v)`` (world-frame error)."""
    e = np.empty(3)
    rotation_error(R_ref, R, e)
    for i in range(3):
        vel = _row_dot(J6, 3 + i, v)
        r_out[i] = w * (-kp * e[i] - kd * vel - drift[3 + i])
        for k in range(J6.shape[1]):
            J_out[i, k] = w * J6[3 + i, k]


@njit(cache=True)
def com_task(com: np.ndarray, vcom: np.ndarray, acom: np.ndarray, ref: np.ndarray, Jcom: np.ndarray, axes: np.ndarray,
             w: np.ndarray, kp: float, kd: float, J_out: np.ndarray, r_out: np.ndarray) -> None:
    """Write the CoM rows on ``axes``: ``w Jcom`` and ``w (-kp (c - ref) - kd dc - dJ v)``."""
    for a in range(axes.shape[0]):
        i = axes[a]
        r_out[a] = w[a] * (-kp * (com[i] - ref[i]) - kd * vcom[i] - acom[i])
        for k in range(Jcom.shape[1]):
            J_out[a, k] = w[a] * Jcom[i, k]


@njit(cache=True)
def momentum_task(Ag: np.ndarray, hg: np.ndarray, dhg: np.ndarray, kp: float, w: float, J_out: np.ndarray,
                  r_out: np.ndarray) -> None:
    """Angular momentum (x, y) damped to zero: ``w Ag[3:5]`` and ``w (-kp h - dAg v)`` (h = Ag v, dAg v at a = 0)."""
    for i in range(2):
        r_out[i] = w * (-kp * hg[3 + i] - dhg[3 + i])
        for k in range(Ag.shape[1]):
            J_out[i, k] = w * Ag[3 + i, k]


@njit(cache=True)
def dynamics_rows(M: np.ndarray, h: np.ndarray, JcT: np.ndarray, A_dv: np.ndarray, A_f: np.ndarray,
                  lb: np.ndarray) -> None:
    """Write the base rows of ``M dv - Jc' f = -h`` (CRBA filled M's upper triangle only)."""
    n = M.shape[1]
    for i in range(6):
        for k in range(n):
            A_dv[i, k] = M[i, k] if k >= i else M[k, i]
        for c in range(JcT.shape[1]):
            A_f[i, c] = -JcT[i, c]
        lb[i] = -h[i]


@njit(cache=True)
def joint_limit_rows(q: np.ndarray, v: np.ndarray, qlo: np.ndarray, qhi: np.ndarray, vmax: np.ndarray, H: float,
                     c: float, idt: float, vlo: np.ndarray, vhi: np.ndarray, lb: np.ndarray, ub: np.ndarray) -> None:
    """Bounds on the joints' dv: position limits ``H`` ahead (``2 (q_lim - q - H v) / H^2``) within velocity limits."""
    for i in range(qlo.shape[0]):
        qi, vi = q[7 + i], v[6 + i]
        vlo[i] = (-vmax[i] - vi) * idt
        vhi[i] = (vmax[i] - vi) * idt
        ahead = H * vi + qi
        lo = max((qlo[i] - ahead) * c, vlo[i])
        hi = min((qhi[i] - ahead) * c, vhi[i])
        lb[i] = min(lo, hi)
        ub[i] = max(hi, lo)


@njit(cache=True)
def posture_gradient(q: np.ndarray, v: np.ndarray, ref: np.ndarray, weights: np.ndarray, kp: float, kd: float,
                     g: np.ndarray) -> None:
    """Write the posture task's gradient ``w (kp (q - ref) + kd v)`` on the joints."""
    for i in range(ref.shape[0]):
        g[i] = weights[i] * ((q[7 + i] - ref[i]) * kp + kd * v[6 + i])


@njit(cache=True)
def gather(M: np.ndarray, rows: np.ndarray, cols: np.ndarray, scale: np.ndarray, out: np.ndarray) -> float:
    """``out[k] = M[rows[k], cols[k]] * scale[k]`` (a sparse matrix's values from the dense one); their sum."""
    s = 0.0
    for k in range(rows.shape[0]):
        out[k] = M[rows[k], cols[k]] * scale[k]
        s += out[k]
    return s


@njit(cache=True)
def scale_vector(x: np.ndarray, scale: np.ndarray, out: np.ndarray) -> float:
    """``out = x * scale``; the sum of ``out`` (NaN or infinite when an entry is)."""
    s = 0.0
    for i in range(x.shape[0]):
        out[i] = x[i] * scale[i]
        s += out[i]
    return s


@njit(cache=True)
def scale_bounds(lb: np.ndarray, ub: np.ndarray, scale: np.ndarray, inf: float, lb_out: np.ndarray,
                 ub_out: np.ndarray) -> bool:
    """``lb * scale`` and ``ub * scale`` clipped to ``[-inf, inf]`` (the solver's infinity); True if a bound is NaN."""
    nan = False
    for i in range(lb.shape[0]):
        lo, hi = lb[i] * scale[i], ub[i] * scale[i]
        if lo != lo or hi != hi:
            nan = True
        lb_out[i] = max(lo, -inf)
        ub_out[i] = min(hi, inf)
    return nan


@njit(cache=True)
def extrapolate(older: np.ndarray, newer: np.ndarray, out: np.ndarray) -> None:
    """``out = 2 newer - older``: the next point of the line through two successive solutions."""
    for i in range(out.shape[0]):
        out[i] = newer[i] + (newer[i] - older[i])
