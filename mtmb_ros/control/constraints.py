"""The controller's hard constraints besides the contacts: dynamics, joint limits, and the friction pyramids."""

from typing import Any

import numpy as np

from . import kernels
from .config import WbcConfig
from .layout import QPArrays


def friction_pyramid(qp: QPArrays, rows: slice, cols: slice, mu: float) -> None:
    """Linearised friction cones ``|f_t| <= mu f_n`` (two tangents) of consecutive contact points.

    ``cols``: the points' forces, 3 per point (two tangents, then the normal); ``rows``: 4 per point.
    The rows are constant: each force is expressed in its contact's own frame.
    """
    a = qp.A[rows, cols]
    for j in range(a.shape[1] // 3):
        r, c = 4 * j, 3 * j
        a[r, c], a[r, c + 2] = 1.0, -mu
        a[r + 1, c], a[r + 1, c + 2] = -1.0, -mu
        a[r + 2, c + 1], a[r + 2, c + 2] = 1.0, -mu
        a[r + 3, c + 1], a[r + 3, c + 2] = -1.0, -mu
    qp.lb[rows] = -np.inf
    qp.ub[rows] = 0.0


class Dynamics:
    """Floating-base dynamics ``M dv + h = S' tau + Jc' f``.

    The base rows are equalities; the actuated rows (with ``torque_rows``) bound the torques by the efforts.
    """

    def __init__(self, data: Any, qp: QPArrays, tau_max: np.ndarray, torque_rows: bool) -> None:
        self._JcT, self.torque_rows = qp.JcT, torque_rows
        self._M, self._h = data.M, data.nle       # views into the data (made once: a property read costs 0.2 us)
        dv, f = qp.cols['dv'], qp.cols.span('foot_forces', 'hand_forces')
        r, t = qp.rows['dynamics'], qp.rows['torques']
        self._A, self._Af, self._lb, self._ub = qp.A[r, dv], qp.A[r, f], qp.lb[r], qp.ub[r]
        self._At, self._Atf, self._lbt, self._ubt = qp.A[t, dv], qp.A[t, f], qp.lb[t], qp.ub[t]
        self._tau_max = tau_max
        nv = dv.stop - dv.start
        self._tril = np.tril_indices(nv, -1)

    def update(self, q: np.ndarray, v: np.ndarray) -> None:
        M, h = self._M, self._h
        # CRBA fills the upper triangle only: the kernel reads the base rows' 6 x 6 block from it.
        kernels.dynamics_rows(M, h, self._JcT, self._A, self._Af, self._lb)
        self._ub[:] = self._lb
        if self.torque_rows:
            M[self._tril] = M.T[self._tril]
            self._At[:] = M[6:]
            np.negative(self._JcT[6:], out=self._Atf)
            np.subtract(-self._tau_max, h[6:], out=self._lbt)
            np.subtract(self._tau_max, h[6:], out=self._ubt)

    def relax(self) -> None:
        """Drop the torque bounds (the simulated servos clamp to the efforts anyway)."""
        if self.torque_rows:
            self._lbt[:], self._ubt[:] = -np.inf, np.inf


class JointLimits:
    """Joint position limits, enforced ``limit_horizon`` ahead, and velocity limits, as bounds on dv."""

    def __init__(self, qp: QPArrays, qlo: np.ndarray, qhi: np.ndarray, vmax: np.ndarray, cfg: WbcConfig) -> None:
        r = qp.rows['limits']
        n = r.stop - r.start
        qp.A[r, qp.cols['dv']][:, 6:] = np.eye(n)
        self._lb, self._ub = qp.lb[r], qp.ub[r]
        self._qlo, self._qhi, self._vmax = qlo, qhi, vmax
        self._H, self._idt = cfg.limit_horizon, 1.0 / cfg.dt
        self._c = 2.0 / self._H ** 2
        self.vlo, self.vhi = np.zeros(n), np.zeros(n)

    def update(self, q: np.ndarray, v: np.ndarray) -> None:
        # 2 (q_lim - q - H v) / H^2, capped by the velocity limits
        kernels.joint_limit_rows(q, v, self._qlo, self._qhi, self._vmax, self._H, self._c, self._idt, self.vlo,
                                 self.vhi, self._lb, self._ub)

    def relax(self) -> None:
        """Keep the velocity limits only (a joint at its position limit at full speed can make the QP infeasible)."""
        self._lb[:], self._ub[:] = self.vlo, self.vhi
