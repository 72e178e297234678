"""QP solvers behind one small interface: minimise 1/2 x'Px + g'x subject to lb <= Ax <= ub.

The first ``n_eq`` rows of A are always equalities (lb == ub); other rows may become equalities too. The
sparsity patterns of P (upper triangle) and A are fixed at construction from boolean masks, so that OSQP can
update its matrices in place step after step; ProxQP (dense) takes the matrices as they are.
A solver never raises on a bad problem: ``solve`` returns ``(x, ok)`` with ``ok`` False when it failed.
"""

import math

import numpy as np


class QPSolver:
    """Common interface; ``solve`` returns the solution and whether the solver succeeded."""

    name = 'base'
    dense = False        # True: the backend takes dense matrices (the controller then condenses its cost)
    constant_P = False   # set by a caller whose P never changes after the first solve (skips its update)

    def __init__(self, n, m, n_eq, P_mask, A_mask, settings=None):
        self.n, self.m, self.n_eq = n, m, n_eq
        self.settings = dict(settings or {})

    def reset(self):
        """Forget warm-start state (called at every episode start, for bit-for-bit reproducibility)."""
        self._prob = self._qp = None

    def _fail(self, why):
        self.last_status = why
        self.reset()
        return np.full(self.n, np.nan), False

    def solve(self, P, g, A, lb, ub):
        raise NotImplementedError


class OsqpSolver(QPSolver):
    """OSQP with a fixed sparsity pattern: values are gathered from the dense matrices with precomputed indices."""

    name = 'osqp'

    def __init__(self, n, m, n_eq, P_mask, A_mask, settings=None):
        super().__init__(n, m, n_eq, P_mask, A_mask, settings)
        import scipy.sparse as sp
        P_up = np.triu(P_mask)
        # CSC order: column-major, so index the transposed C-ordered arrays.
        pc, pr = np.nonzero(P_up.T)
        ac, ar = np.nonzero(A_mask.T)
        self._p_idx = pr * n + pc
        self._a_idx = ar * n + ac
        self._Pcsc = sp.csc_matrix((np.ones(len(pr)), (pr, pc)), shape=(n, n))
        self._Acsc = sp.csc_matrix((np.ones(len(ar)), (ar, ac)), shape=(m, n))
        self._Px = np.empty(len(pr))
        self._Ax = np.empty(len(ar))
        # Tolerances: absolute 1e-4, relative 1e-3 (OSQP's default over-relaxation alpha 1.6, a termination check
        # every 5 iterations). 21 ADMM iterations per step against 46 with a relative 1e-4, and 50 with 1e-5 and
        # alpha 1.8 (the settings of session 2); the same status on 99.6% of 500 episodes and on saved / not
        # saved on all (bench/control_rate.py --variants osqp_rel_1e-4, osqp_1e-5).
        self._defaults = dict(verbose=False, eps_abs=1e-4, eps_rel=1e-3, max_iter=4000, polishing=False,
                              warm_starting=True, adaptive_rho=True, check_termination=5, alpha=1.6)
        self._defaults.update(self.settings)
        self._prob = None

    def _setup(self, g, lb, ub, **extra):
        import osqp
        self._Pcsc.data[:] = self._Px
        self._Acsc.data[:] = self._Ax
        self._prob = osqp.OSQP()
        self._prob.setup(self._Pcsc, g, self._Acsc, lb, ub, **dict(self._defaults, **extra))
        self._Px_set = self._Px.copy()
        self._inf = float(self._prob.constant('OSQP_INFTY'))

    def _update(self, g, lb, ub):
        """Update the data in place: P only if it changed (a constant P saves its copy), bounds clipped to OSQP's inf.

        Calls the extension object of ``osqp.OSQP`` directly: its Python ``update`` costs tens of microseconds
        per call in argument checks and derivative bookkeeping that this controller never uses.
        """
        s = self._prob._solver
        s.update_data_vec(q=g, l=np.maximum(lb, -self._inf), u=np.minimum(ub, self._inf))
        if self.constant_P or np.array_equal(self._Px, self._Px_set):
            s.update_data_mat(P_x=None, P_i=None, A_x=self._Ax, A_i=None)
        else:
            self._Px_set[:] = self._Px
            s.update_data_mat(P_x=self._Px, P_i=None, A_x=self._Ax, A_i=None)

    def _run(self):
        s = self._prob._solver
        s.solve()
        return s.info.status_val, s.solution.x

    def solve(self, P, g, A, lb, ub):
        if self._prob is None or not self.constant_P:
            np.take(P.ravel(), self._p_idx, out=self._Px)
        np.take(A.ravel(), self._a_idx, out=self._Ax)
        if not _well_formed(self._Px, g, self._Ax, lb, ub):
            return self._fail('non-finite problem data (NaN state?)')
        try:
            if self._prob is None:
                self._setup(g, lb, ub)
            else:
                self._update(g, lb, ub)
            status, x = self._run()
            if status not in (1, 2):
                # A warm start from a very different previous problem (a contact just switched) can stall
                # ADMM: retry once from a cold start with a larger iteration budget before giving up.
                self._setup(g, lb, ub, max_iter=5 * self._defaults['max_iter'])
                status, x = self._run()
        except ValueError as e:          # OSQP raises on a KKT system it cannot factor
            return self._fail(f'OSQP error: {e}')
        self.last_status = self._prob._solver.info.status
        ok = status in (1, 2) and np.all(np.isfinite(x))
        if not ok:
            self._prob = None
        return x, bool(ok)


class ProxqpSolver(QPSolver):
    """ProxQP (proxsuite, dense backend); the leading ``n_eq`` rows go to its equality block."""

    name = 'proxqp'
    dense = True

    def __init__(self, n, m, n_eq, P_mask, A_mask, settings=None):
        super().__init__(n, m, n_eq, P_mask, A_mask, settings)
        self._qp = None
        self._eps = float(self.settings.get('eps_abs', 1e-5))
        self._max_iter = int(self.settings.get('max_iter', 1000))

    def _init(self, P, g, Aeq, beq, C, cl, cu, max_iter):
        from proxsuite import proxqp
        self._qp = proxqp.dense.QP(self.n, self.n_eq, self.m - self.n_eq)
        self._qp.settings.eps_abs = self._eps
        self._qp.settings.max_iter = max_iter
        self._qp.settings.verbose = False
        # Residuals alone can stop ProxQP 1e-3 away from the optimum; the duality gap check closes that.
        self._qp.settings.check_duality_gap = True
        self._qp.settings.eps_duality_gap_abs = self._eps
        self._qp.settings.initial_guess = proxqp.InitialGuess.WARM_START_WITH_PREVIOUS_RESULT
        self._qp.init(P, g, Aeq, beq, C, cl, cu)

    def solve(self, P, g, A, lb, ub):
        from proxsuite import proxqp
        e = self.n_eq
        if not _well_formed(P, g, A, lb, ub):
            return self._fail('non-finite problem data (NaN state?)')
        args = (P, g, A[:e], lb[:e], A[e:], lb[e:], ub[e:])
        if self._qp is None:
            self._init(*args, self._max_iter)
        else:
            self._qp.update(*args)
        self._qp.solve()
        solved = proxqp.QPSolverOutput.PROXQP_SOLVED
        if self._qp.results.info.status != solved:
            self._init(*args, 10 * self._max_iter)     # cold retry, as for OSQP
            self._qp.solve()
        x = self._qp.results.x
        self.last_status = str(self._qp.results.info.status)
        ok = self._qp.results.info.status == solved and np.all(np.isfinite(x))
        if not ok:
            self._qp = None
        return x, bool(ok)


def _well_formed(P, g, A, lb, ub):
    """Whether the matrices and the cost are finite and the bounds free of NaN (infinite bounds are fine).

    Fast path: a sum is finite only if every term is, and a sum of bounds is NaN only if a bound is NaN or
    bounds of both signs are infinite; anything else (or an overflow) falls back to the element-wise check.
    """
    if (math.isfinite(P.sum() + g.sum() + A.sum()) and not math.isnan(lb.sum())
            and not math.isnan(ub.sum())):
        return True
    return bool(np.isfinite(P).all() and np.isfinite(g).all() and np.isfinite(A).all()
                and not np.isnan(lb).any() and not np.isnan(ub).any())


BACKENDS = {'osqp': OsqpSolver, 'proxqp': ProxqpSolver}


def make_solver(name, *args, **kwargs):
    """Build the backend called ``name`` ('osqp' or 'proxqp')."""
    try:
        cls = BACKENDS[name]
    except KeyError:
        raise ValueError(f'unknown QP backend {name!r}; choose one of {sorted(BACKENDS)}') from None
    return cls(*args, **kwargs)
