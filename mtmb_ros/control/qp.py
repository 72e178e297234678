"""QP solvers behind one small interface: minimise 1/2 x'Px + g'x subject to lb <= Ax <= ub.

The first ``n_eq`` rows of A are always equalities (lb == ub); other rows may become equalities too. The
sparsity patterns of P (upper triangle) and A are fixed at construction from boolean masks, so that OSQP can
update its matrices in place step after step; ProxQP (dense) takes the matrices as they are.
A solver never raises on a bad problem: ``solve`` returns ``(x, ok)`` with ``ok`` False when it failed.

``scaling='cold_start'`` (OSQP) computes OSQP's equilibration at each cold start only and gives OSQP the
scaled problem with its own scaling off; ``scaling='every_step'`` is OSQP's own (``equilibration.py``).

``iteration_cap`` > 0 (OSQP): a solve stops after that many ADMM iterations. Its iterate is the step's
solution when it is nearly feasible: OSQP called it solved inaccurate (primal and dual residuals within ten
times its tolerances), or its primal residual alone is within ten times OSQP's primal tolerance (a feasible
step whose cost is not yet optimal). Otherwise the solve goes on, warm, to OSQP's ``max_iter`` (4,000) and a
cold retry, as with 0 (the reference's), so that an infeasible QP still fails. The few nearly infeasible QPs of
an episode (a joint at its limit while a hand chases a target out of reach) take hundreds to thousands of
iterations, most of them spent on the dual residual, where the median step takes 10.

``warm_start='extrapolate'`` (OSQP): a warm step starts ADMM from the straight-line prediction of the last two
steps' primal and dual solutions, ``2 s_k - s_(k-1)``, instead of the last one (``'previous'``, OSQP's own warm
start). Consecutive control steps solve slowly varying problems: the prediction is closer to the new solution
and the step takes about a third fewer iterations to the same tolerances. The history restarts with every
cold start (a new problem object, or a new scaling).
"""

import math
import signal
from typing import Any, Dict, Mapping, Optional, Tuple, Type

import numpy as np

from . import kernels
from .equilibration import ruiz


SCALINGS = ('cold_start', 'every_step')
WARM_STARTS = ('extrapolate', 'previous')
OSQP_SIGINT = 10                            # OSQP's status of a solve it stopped on Ctrl-C
OSQP_MAX_ITER_REACHED = 7
CAP_TOLERANCE = 10.0         # x OSQP's primal tolerance: how far from feasible a capped iterate may be (its own)


class QPSolver:
    """Common interface; ``solve`` returns the solution and whether the solver succeeded."""

    name = 'base'
    dense = False        # True: the backend takes dense matrices (the controller then condenses its cost)
    constant_P = False   # set by a caller whose P never changes after the first solve (skips its update)
    _prob: Any           # OSQP's problem object (an untyped library): None before its set-up and after a failure
    _qp: Any             # ProxQP's, likewise
    last_status: str

    def __init__(self, n: int, m: int, n_eq: int, P_mask: np.ndarray, A_mask: np.ndarray,
                 settings: Optional[Mapping[str, Any]] = None, scaling: str = 'every_step',
                 iteration_cap: int = 0, warm_start: str = 'previous') -> None:
        self.n, self.m, self.n_eq = n, m, n_eq
        self.settings = dict(settings or {})
        if iteration_cap < 0:
            raise ValueError(f'QP iteration cap must be >= 0, got {iteration_cap}')
        self.iteration_cap = int(iteration_cap)
        if scaling not in SCALINGS:
            raise ValueError(f'QP scaling must be one of {SCALINGS}, got {scaling!r}')
        self.scaling = scaling
        if warm_start not in WARM_STARTS:
            raise ValueError(f'QP warm start must be one of {WARM_STARTS}, got {warm_start!r}')
        self.warm_start = warm_start

    def reset(self) -> None:
        """Forget warm-start state (called at every episode start, for bit-for-bit reproducibility)."""
        self._prob = self._qp = None

    def _fail(self, why: str) -> Tuple[np.ndarray, bool]:
        self.last_status = why
        self.reset()
        return np.full(self.n, np.nan), False

    def solve(self, P: np.ndarray, g: np.ndarray, A: np.ndarray, lb: np.ndarray,
              ub: np.ndarray) -> Tuple[np.ndarray, bool]:
        raise NotImplementedError


class OsqpSolver(QPSolver):
    """OSQP with a fixed sparsity pattern: values are gathered from the dense matrices with precomputed indices."""

    name = 'osqp'

    def __init__(self, n: int, m: int, n_eq: int, P_mask: np.ndarray, A_mask: np.ndarray,
                 settings: Optional[Mapping[str, Any]] = None, scaling: str = 'every_step',
                 iteration_cap: int = 0, warm_start: str = 'previous') -> None:
        super().__init__(n, m, n_eq, P_mask, A_mask, settings, scaling, iteration_cap, warm_start)
        import osqp
        import scipy.sparse as sp
        P_up = np.triu(P_mask)
        # CSC order: column-major, so list the nonzeros of the transposed masks.
        pc, pr = np.nonzero(P_up.T)
        ac, ar = np.nonzero(A_mask.T)
        self._pr, self._pc, self._ar, self._ac = pr, pc, ar, ac
        self._Pcsc = sp.csc_matrix((np.ones(len(pr)), (pr, pc)), shape=(n, n))
        self._Acsc = sp.csc_matrix((np.ones(len(ar)), (ar, ac)), shape=(m, n))
        # Tolerances: absolute 1e-4, relative 1e-3 (OSQP's default over-relaxation alpha 1.6, a termination check
        # every 5 iterations). 21 ADMM iterations per step against 46 with a relative 1e-4, and 50 with 1e-5 and
        # alpha 1.8; the same status on 99.6% of 500 episodes and on saved / not saved on all
        # (bench/control_rate.py --variants osqp_rel_1e-4, osqp_1e-5).
        self._defaults = dict(verbose=False, eps_abs=1e-4, eps_rel=1e-3, max_iter=4000, polishing=False,
                              warm_starting=True, adaptive_rho=True, check_termination=5, alpha=1.6)
        self._defaults.update(self.settings)
        self._max_iter = int(self._defaults['max_iter'])
        self._retry_iter = 5 * self._max_iter
        self._eps = float(self._defaults['eps_abs']), float(self._defaults['eps_rel'])
        self._took_capped = False
        if self.iteration_cap:
            self._defaults['max_iter'] = min(self.iteration_cap, self._max_iter)
        self._own_scaling = scaling == 'cold_start'
        self._iterations = int(self._defaults.get('scaling', 10))
        if self._own_scaling:
            self._defaults['scaling'] = 0
        self._inf = float(osqp.constant('OSQP_INFTY'))
        # The values OSQP gets (scaled with cold_start), and the factors that scale them (ones otherwise).
        self._Px, self._Ax = np.empty(len(pr)), np.empty(len(ar))
        self._g, self._lb, self._ub, self._x = np.empty(n), np.empty(m), np.empty(m), np.empty(n)
        self._p_scale, self._a_scale = np.ones(len(pr)), np.ones(len(ar))
        self._D, self._E, self._cD = np.ones(n), np.ones(m), np.ones(n)
        # The last two solutions OSQP returned (x, y of the problem it solves) since its last set-up, and the
        # prediction's buffers (warm_start 'extrapolate').
        self._extrapolate = self.warm_start == 'extrapolate'
        self._history: list = []
        self._x_guess, self._y_guess = np.empty(n), np.empty(m)
        self._prob = None

    def _equilibrate(self, P: np.ndarray, g: np.ndarray, A: np.ndarray) -> None:
        """Compute this cold start's scaling (``cold_start``): OSQP's Ruiz factors of today's problem."""
        P = np.triu(P)
        D, E, c = ruiz(P + np.triu(P, 1).T, A, g, self._iterations)
        self._D, self._E, self._cD = D, E, c * D
        self._p_scale = c * D[self._pr] * D[self._pc]
        self._a_scale = E[self._ar] * D[self._ac]

    def _load(self, P: np.ndarray, g: np.ndarray, A: np.ndarray, lb: np.ndarray, ub: np.ndarray,
              with_P: bool) -> bool:
        """Gather and scale the problem into the buffers OSQP reads; False if it is not finite (or a bound NaN)."""
        s = kernels.gather(A, self._ar, self._ac, self._a_scale, self._Ax)
        if with_P:
            s += kernels.gather(P, self._pr, self._pc, self._p_scale, self._Px)
        s += kernels.scale_vector(g, self._cD, self._g)
        nan = kernels.scale_bounds(lb, ub, self._E, self._inf, self._lb, self._ub)
        if math.isfinite(s) and not nan:
            return True
        return _well_formed(P, g, A, lb, ub)     # an overflowing sum of finite values is still finite

    def _setup(self, P: np.ndarray, g: np.ndarray, A: np.ndarray, lb: np.ndarray, ub: np.ndarray,
               **extra: Any) -> None:
        import osqp
        if self._own_scaling:
            self._equilibrate(P, g, A)
        self._load(P, g, A, lb, ub, True)
        self._Pcsc.data[:] = self._Px
        self._Acsc.data[:] = self._Ax
        self._prob = osqp.OSQP()
        self._prob.setup(self._Pcsc, self._g, self._Acsc, self._lb, self._ub, **dict(self._defaults, **extra))
        self._Px_set = self._Px.copy()
        self._history.clear()

    def _update(self) -> None:
        """Update the data in place: P only if it changed (a constant P saves its copy).

        Calls the extension object of ``osqp.OSQP`` directly: its Python ``update`` costs tens of microseconds
        per call in argument checks and derivative bookkeeping that this controller never uses.
        """
        s = self._prob._solver
        s.update_data_vec(self._g, self._lb, self._ub)                 # (q, l, u)
        if self.constant_P or np.array_equal(self._Px, self._Px_set):
            s.update_data_mat(None, None, self._Ax, None)              # (P_x, P_i, A_x, A_i)
        else:
            self._Px_set[:] = self._Px
            s.update_data_mat(self._Px, None, self._Ax, None)

    def _run(self) -> Tuple[int, np.ndarray]:
        """Solve; return the status and the (unscaled) solution, in a buffer of this solver's."""
        s = self._prob._solver
        s.solve()
        while s.info.status_val == OSQP_SIGINT:
            # OSQP catches SIGINT during a solve and only reports it: hand it on to the process's own handler
            # (rclpy's shutdown, Python's KeyboardInterrupt), then finish the step if that handler returns.
            signal.raise_signal(signal.SIGINT)
            s.solve()
        solution = s.solution
        self._raw = x = solution.x        # OSQP's own solution (scaled with cold_start), a fresh array
        self._x_sum = kernels.scale_vector(x, self._D, self._x)   # D is ones without cold_start
        self._solution = solution
        return s.info.status_val, self._x

    def _remember(self) -> None:
        """Keep the step's solution for the next steps' prediction (the binding's fresh arrays: no copy)."""
        h = self._history
        h.append((self._raw, self._solution.y))
        if len(h) > 2:
            del h[0]

    def _predict(self) -> None:
        """Start this warm step from the line through the last two solutions (``warm_start`` 'extrapolate')."""
        (x0, y0), (x1, y1) = self._history
        kernels.extrapolate(x0, x1, self._x_guess)
        kernels.extrapolate(y0, y1, self._y_guess)
        self._prob._solver.warm_start(self._x_guess, self._y_guess)

    def _feasible(self, A: np.ndarray, lb: np.ndarray, ub: np.ndarray, x: np.ndarray) -> bool:
        """Say whether ``x`` passes OSQP's primal test with ``CAP_TOLERANCE`` times its tolerances.

        The test is OSQP's on the problem it solves (scaled by E with cold_start): |Ax - z| against
        eps_abs + eps_rel max(|Ax|, |z|), z the projection of Ax on the bounds.
        """
        if not math.isfinite(self._x_sum):
            return False
        ax = self._E * (A @ x)
        z = np.clip(ax, self._E * lb, self._E * ub)
        eps_abs, eps_rel = self._eps
        norm = max(float(np.abs(ax).max()), float(np.abs(z).max()))
        return float(np.abs(ax - z).max()) <= CAP_TOLERANCE * (eps_abs + eps_rel * norm)

    def _capped(self, A: np.ndarray, lb: np.ndarray, ub: np.ndarray, x: np.ndarray) -> Tuple[int, np.ndarray]:
        """Take a capped iterate that is nearly feasible (as status 2); else go on, warm, up to max_iter."""
        if self._feasible(A, lb, ub, x):
            self._took_capped = True
            return 2, x
        if self.iteration_cap >= self._max_iter:
            return OSQP_MAX_ITER_REACHED, x
        prob = self._prob
        prob.settings.max_iter = self._max_iter - self.iteration_cap
        prob._solver.update_settings(prob.settings)
        try:
            return self._run()
        finally:
            prob.settings.max_iter = self.iteration_cap
            prob._solver.update_settings(prob.settings)

    def solve(self, P: np.ndarray, g: np.ndarray, A: np.ndarray, lb: np.ndarray,
              ub: np.ndarray) -> Tuple[np.ndarray, bool]:
        try:
            if self._prob is None:
                if not _well_formed(P, g, A, lb, ub):
                    return self._fail('non-finite problem data (NaN state?)')
                self._setup(P, g, A, lb, ub)
            else:
                if not self._load(P, g, A, lb, ub, not self.constant_P):
                    return self._fail('non-finite problem data (NaN state?)')
                self._update()
                if len(self._history) == 2:
                    self._predict()
            status, x = self._run()
            self._took_capped = False
            if status == OSQP_MAX_ITER_REACHED and self.iteration_cap:
                status, x = self._capped(A, lb, ub, x)
            if status not in (1, 2):
                # A warm start from a very different previous problem (a contact just switched) can stall
                # ADMM: retry once from a cold start with a larger iteration budget before giving up.
                self._setup(P, g, A, lb, ub, max_iter=self._retry_iter)
                status, x = self._run()
        except ValueError as e:          # OSQP raises on a KKT system it cannot factor
            return self._fail(f'OSQP error: {e}')
        self.last_status = self._prob._solver.info.status
        if self._took_capped:
            self.last_status = f'iteration cap {self.iteration_cap}: primal feasible'
        ok = status in (1, 2) and (math.isfinite(self._x_sum) or bool(np.isfinite(x).all()))
        if not ok:
            self._prob = None
        elif self._extrapolate:
            self._remember()
        return x, bool(ok)


class ProxqpSolver(QPSolver):
    """ProxQP (proxsuite, dense backend); the leading ``n_eq`` rows go to its equality block."""

    name = 'proxqp'
    dense = True

    def __init__(self, n: int, m: int, n_eq: int, P_mask: np.ndarray, A_mask: np.ndarray,
                 settings: Optional[Mapping[str, Any]] = None, scaling: str = 'every_step',
                 iteration_cap: int = 0, warm_start: str = 'previous') -> None:
        super().__init__(n, m, n_eq, P_mask, A_mask, settings, scaling, iteration_cap, warm_start)
        self._qp = None
        self._eps = float(self.settings.get('eps_abs', 1e-5))
        self._max_iter = int(self.settings.get('max_iter', 1000))

    def _init(self, P: np.ndarray, g: np.ndarray, Aeq: np.ndarray, beq: np.ndarray, C: np.ndarray, cl: np.ndarray,
              cu: np.ndarray, max_iter: int) -> None:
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

    def solve(self, P: np.ndarray, g: np.ndarray, A: np.ndarray, lb: np.ndarray,
              ub: np.ndarray) -> Tuple[np.ndarray, bool]:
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


def _well_formed(P: np.ndarray, g: np.ndarray, A: np.ndarray, lb: np.ndarray, ub: np.ndarray) -> bool:
    """Whether the matrices and the cost are finite and the bounds free of NaN (infinite bounds are fine).

    Fast path: a sum is finite only if every term is, and a sum of bounds is NaN only if a bound is NaN or
    bounds of both signs are infinite; anything else (or an overflow) falls back to the element-wise check.
    """
    if (math.isfinite(P.sum() + g.sum() + A.sum()) and not math.isnan(lb.sum())
            and not math.isnan(ub.sum())):
        return True
    return bool(np.isfinite(P).all() and np.isfinite(g).all() and np.isfinite(A).all()
                and not np.isnan(lb).any() and not np.isnan(ub).any())


BACKENDS: Dict[str, Type[QPSolver]] = {'osqp': OsqpSolver, 'proxqp': ProxqpSolver}


def make_solver(name: str, *args: Any, **kwargs: Any) -> QPSolver:
    """Build the backend called ``name`` ('osqp' or 'proxqp')."""
    try:
        cls = BACKENDS[name]
    except KeyError:
        raise ValueError(f'unknown QP backend {name!r}; choose one of {sorted(BACKENDS)}') from None
    return cls(*args, **kwargs)
