"""QP backends: the same small problem gives the same answer; bad data fails without raising."""

import numpy as np
import pytest

from mtmb_ros.control.qp import _well_formed, make_solver


def _problem():
    # min 1/2 |x - (1, 2, 3)|^2  s.t.  x0 + x1 + x2 = 3 (equality row first), 0 <= x <= 1.5
    P = np.eye(3)
    g = -np.array([1.0, 2.0, 3.0])
    A = np.vstack([np.ones((1, 3)), np.eye(3)])
    lb = np.array([3.0, 0.0, 0.0, 0.0])
    ub = np.array([3.0, 1.5, 1.5, 1.5])
    return P, g, A, lb, ub


@pytest.mark.parametrize('backend', ['osqp', 'proxqp'])
def test_backends_solve_a_known_problem(backend):
    P, g, A, lb, ub = _problem()
    s = make_solver(backend, 3, 4, 1, P != 0, A != 0)
    x, ok = s.solve(P, g, A, lb, ub)
    assert ok
    assert np.allclose(x, [0.25, 1.25, 1.5], atol=1e-3)   # x2 at its bound, the rest shifted equally
    x2, ok2 = s.solve(P, g, A, lb, ub)                     # warm-started second solve
    assert ok2 and np.allclose(x2, x, atol=1e-3)


@pytest.mark.parametrize('backend', ['osqp', 'proxqp'])
def test_nan_data_fails_cleanly_then_the_solver_recovers(backend):
    P, g, A, lb, ub = _problem()
    s = make_solver(backend, 3, 4, 1, np.ones((3, 3), bool), np.ones((4, 3), bool))
    bad = P.copy()
    bad[0, 0] = np.nan
    x, ok = s.solve(bad, g, A, lb, ub)
    assert not ok and np.isnan(x).all() and 'non-finite' in s.last_status
    x, ok = s.solve(P, g, A, lb, ub)
    assert ok


def test_infeasible_problem_reports_failure():
    P, g, A, lb, ub = _problem()
    lb[0] = ub[0] = 10.0          # x0 + x1 + x2 = 10 with each x <= 1.5
    for backend in ('osqp', 'proxqp'):
        s = make_solver(backend, 3, 4, 1, P != 0, A != 0)
        assert s.solve(P, g, A, lb, ub)[1] is False


def test_unknown_backend_is_a_clear_error():
    with pytest.raises(ValueError, match='unknown QP backend'):
        make_solver('cplex', 1, 1, 0, np.ones((1, 1), bool), np.ones((1, 1), bool))


def test_well_formed_fast_path_agrees_with_the_element_wise_check():
    rng = np.random.default_rng(0)
    P, g, A = np.eye(3), rng.normal(size=3), rng.normal(size=(4, 3))
    lb, ub = np.array([-np.inf, -1.0, 0.0, -np.inf]), np.array([np.inf, 1.0, 0.0, 2.0])
    assert _well_formed(P, g, A, lb, ub)                   # infinite bounds of both signs are fine
    assert _well_formed(P, g, A, np.array([-np.inf, np.inf, 0.0, 0.0]), ub)    # -inf + inf: the slow path
    big = np.full((4, 3), 1e308)                           # the sum overflows, every entry is finite
    assert _well_formed(P, g, big, lb, ub)
    for bad in ('P', 'g', 'A'):
        for value in (np.nan, np.inf):
            args = {'P': P.copy(), 'g': g.copy(), 'A': A.copy()}
            args[bad].flat[1] = value
            assert not _well_formed(args['P'], args['g'], args['A'], lb, ub)
    for which in (0, 1):
        bounds = [lb.copy(), ub.copy()]
        bounds[which][2] = np.nan
        assert not _well_formed(P, g, A, *bounds)


def test_a_constant_p_is_read_at_each_set_up_only():
    # constant_P (the controller's lifted form): P is gathered when OSQP is set up, not at every solve; a
    # failure sets it up again, from the P it is given then.
    P, g, A, lb, ub = _problem()
    s = make_solver('osqp', 3, 4, 1, np.ones((3, 3), bool), A != 0)
    s.constant_P = True
    x, ok = s.solve(P, g, A, lb, ub)
    assert ok and np.allclose(x, [0.25, 1.25, 1.5], atol=1e-3)
    x, ok = s.solve(2 * P, g, A, lb, ub)          # not read: the same optimum as with P
    assert ok and np.allclose(x, [0.25, 1.25, 1.5], atol=1e-3)
    s.reset()
    x, ok = s.solve(2 * P, g, A, lb, ub)          # set up again: min |x|^2 - g'x with P = 2 I
    assert ok and np.allclose(x, [0.5, 1.0, 1.5], atol=1e-3)


def test_cold_start_scaling_solves_like_osqp_scaling():
    # A badly scaled problem (cost and rows over four decades): both scalings reach ProxQP's optimum.
    rng = np.random.default_rng(3)
    n, m = 12, 10
    P = np.diag(10.0 ** rng.uniform(-2, 2, n))
    g = rng.normal(size=n)
    A = rng.normal(size=(m, n)) * 10.0 ** rng.uniform(-2, 2, (m, 1))
    lb, ub = -np.abs(rng.normal(size=m)) - 0.1, np.abs(rng.normal(size=m)) + 0.1
    lb[:2] = ub[:2] = A[:2] @ rng.normal(size=n) * 0.1         # two equality rows first
    exact = make_solver('proxqp', n, m, 2, P != 0, A != 0, {'eps_abs': 1e-10})
    refs = [exact.solve(P, g, A, lb, ub)[0].copy(), exact.solve(P, g, 1.01 * A, lb, ub)[0].copy()]
    for scaling in ('every_step', 'cold_start'):
        s = make_solver('osqp', n, m, 2, P != 0, A != 0, {'eps_abs': 1e-8, 'eps_rel': 1e-8}, scaling)
        x, ok = s.solve(P, g, A, lb, ub)
        assert ok and np.allclose(x, refs[0], atol=1e-4 * np.abs(refs[0]).max())
        x2, ok2 = s.solve(P, g, 1.01 * A, lb, ub)          # a warm update keeps the cold start's scaling
        assert ok2 and np.allclose(x2, refs[1], atol=1e-4 * np.abs(refs[1]).max())


def test_ruiz_equilibrates_the_kkt_columns():
    from mtmb_ros.control.equilibration import ruiz
    rng = np.random.default_rng(4)
    P = np.diag(10.0 ** rng.uniform(-4, 2, 6))
    A = rng.normal(size=(5, 6)) * 10.0 ** rng.uniform(-3, 3, (5, 1))
    D, E, c = ruiz(P, A, rng.normal(size=6), 25)
    As = E[:, None] * A * D[None, :]
    Ps = D[:, None] * P * D[None, :]
    col = np.maximum(np.abs(Ps).max(axis=0), np.abs(As).max(axis=0))
    assert np.all((col > 0.2) & (col < 5.0)) and np.all(np.abs(As).max(axis=1) > 0.2) and c > 0


def test_unknown_scaling_is_refused():
    with pytest.raises(ValueError, match='scaling'):
        make_solver('osqp', 1, 1, 0, np.ones((1, 1), bool), np.ones((1, 1), bool), None, 'sometimes')


def _drifting_problems(steps):
    # A sequence of QPs like a controller's: a cost and bounds that move a little each step, some bounds active.
    rng = np.random.default_rng(6)
    n, m = 20, 16
    P = np.diag(10.0 ** rng.uniform(-1, 1, n))
    A = rng.normal(size=(m, n))
    g0, dg = rng.normal(size=n), rng.normal(size=n) * 0.02
    lb, ub = -np.abs(rng.normal(size=m)) * 0.3, np.abs(rng.normal(size=m)) * 0.3
    lb[:3] = ub[:3] = rng.normal(size=3) * 0.1            # three equality rows first
    return [(P, g0 + k * dg + 0.1 * np.sin(0.05 * k), A, lb, ub) for k in range(steps)], n, m


def test_an_extrapolated_warm_start_reaches_the_same_solutions_in_fewer_iterations():
    problems, n, m = _drifting_problems(60)
    exact = make_solver('proxqp', n, m, 3, np.ones((n, n), bool), np.ones((m, n), bool), {'eps_abs': 1e-10})
    refs = [exact.solve(*p)[0].copy() for p in problems]
    iterations = {}
    for warm in ('previous', 'extrapolate'):
        s = make_solver('osqp', n, m, 3, np.ones((n, n), bool), np.ones((m, n), bool), None, 'cold_start', 0, warm)
        iterations[warm] = 0
        for p, ref in zip(problems, refs):
            x, ok = s.solve(*p)
            assert ok and np.allclose(x, ref, atol=2e-3 * np.abs(ref).max()), warm
            iterations[warm] += s._prob._solver.info.iter
    assert iterations['extrapolate'] < 0.8 * iterations['previous'], iterations


def test_the_extrapolation_restarts_at_every_cold_start():
    # The line through two solutions is drawn within one set-up only: a reset or a failure starts it again.
    problems, n, m = _drifting_problems(4)
    s = make_solver('osqp', n, m, 3, np.ones((n, n), bool), np.ones((m, n), bool), None, 'cold_start', 0,
                    'extrapolate')
    for k, p in enumerate(problems[:3]):
        assert s.solve(*p)[1] and len(s._history) == min(k + 1, 2)
    s.reset()
    assert s.solve(*problems[3])[1] and len(s._history) == 1
    P, g, A, lb, ub = problems[3]
    assert not s.solve(P, g * np.nan, A, lb, ub)[1]
    assert s.solve(*problems[3])[1] and len(s._history) == 1
    with pytest.raises(ValueError, match='warm start'):
        make_solver('osqp', n, m, 3, np.ones((n, n), bool), np.ones((m, n), bool), None, 'cold_start', 0, 'cold')


def _slow_problem():
    # A random QP that OSQP (adaptive rho off, the project's tolerances) solves in 25 iterations.
    rng = np.random.default_rng(5)
    n, m = 40, 30
    P = np.diag(10.0 ** rng.uniform(-3, 1, n))
    A = rng.normal(size=(m, n)) * 10.0 ** rng.uniform(-2, 2, (m, 1))
    return P, rng.normal(size=n), A, -np.abs(rng.normal(size=m)) * 0.01, np.abs(rng.normal(size=m)) * 0.01


def _box_problem():
    # min 1/2 x'Px + g'x over the box [-1, 1]^30, P over six decades: feasible early, optimal late.
    rng = np.random.default_rng(1)
    return np.diag(10.0 ** rng.uniform(-4, 2, 30)), rng.normal(size=30) * 10, np.eye(30), -np.ones(30), np.ones(30)


def test_an_iteration_cap_takes_a_nearly_feasible_iterate_and_goes_on_from_another():
    settings = {'adaptive_rho': False}

    def solve(problem, cap, **extra):
        P, g, A, lb, ub = problem
        s = make_solver('osqp', P.shape[0], A.shape[0], 0, P != 0, A != 0, dict(settings, **extra), 'cold_start',
                        cap)
        x, ok = s.solve(P, g, A, lb, ub)
        return s, x, ok

    slow, box = _slow_problem(), _box_problem()
    free, x_free, ok = solve(slow, 0)
    assert ok and free._prob._solver.info.iter == 25 and free.last_status == 'solved'
    # At 20 iterations OSQP's residuals are within ten times its tolerances: "solved inaccurate", the step's.
    s, x, ok = solve(slow, 20)
    assert ok and s._prob._solver.info.iter == 20 and s.last_status == 'solved inaccurate'
    assert 0 < np.abs(x - x_free).max() < 1e-2 * np.abs(x_free).max()
    # At 5 they are not, nor is the primal residual: the solve goes on, warm, to where the uncapped one ends.
    s, x, ok = solve(slow, 5)
    assert ok and s.last_status == 'solved' and s._prob._solver.info.iter == 20     # 5 + 20
    assert np.allclose(x, x_free, rtol=0, atol=1e-9)
    assert s._prob.settings.max_iter == 5                                           # the cap, for the next step
    # On the box, the iterate at 20 is feasible (to ten times OSQP's primal tolerance) but not yet optimal.
    _, x_box, _ = solve(box, 0)
    s, x, ok = solve(box, 20)
    assert ok and s.last_status == 'iteration cap 20: primal feasible'
    assert np.abs(x).max() <= 1 + 10 * (1e-4 + 1e-3) and 0 < np.abs(x - x_box).max() < 0.1
    # Without a cap, OSQP's max_iter ends the solve (here 5: a failure) and a cold retry with five times it.
    s, x, ok = solve(slow, 0, max_iter=5)
    assert ok and s._prob.settings.max_iter == 25 and s._prob._solver.info.iter == 25
    with pytest.raises(ValueError, match='cap'):
        make_solver('osqp', 40, 30, 0, np.ones((40, 40), bool), np.ones((30, 40), bool), None, iteration_cap=-1)


def test_an_infeasible_problem_fails_under_an_iteration_cap_too():
    P, g, A, lb, ub = _problem()
    lb[0] = ub[0] = 10.0          # x0 + x1 + x2 = 10 with each x <= 1.5
    s = make_solver('osqp', 3, 4, 1, P != 0, A != 0, None, 'cold_start', 10)
    assert s.solve(P, g, A, lb, ub)[1] is False


def test_a_ctrl_c_during_an_osqp_solve_reaches_the_process_handler():
    # OSQP catches SIGINT while it solves and only reports it (a controller node then ignored Ctrl-C and had
    # to be killed): the solver hands the signal on. A problem that takes tens of milliseconds per solve (no
    # termination check: about 0.5 s), and one SIGINT sent while the main thread solves it over and over.
    import signal
    import threading
    import time
    rng = np.random.default_rng(1)
    n, m = 300, 200
    A = rng.normal(size=(m, n)) * (rng.random((m, n)) < 0.05)
    P, g = np.eye(n), rng.normal(size=n)
    lb, ub = -np.ones(m), np.ones(m)
    s = make_solver('osqp', n, m, 0, P != 0, A != 0, settings={'check_termination': 0, 'max_iter': 20000})
    s.solve(P, g, A, lb, ub)               # the set-up (where OSQP does not listen) before the signal
    seen = []
    old = signal.signal(signal.SIGINT, lambda *_: seen.append(time.monotonic()))
    sender = threading.Timer(0.2, signal.pthread_kill, (threading.main_thread().ident, signal.SIGINT))
    try:
        sender.start()
        end = time.monotonic() + 10.0
        solves = 0
        while not seen and time.monotonic() < end:
            x, _ = s.solve(P, g, A, lb, ub)
            solves += 1
    finally:
        sender.cancel()
        signal.signal(signal.SIGINT, old)
    assert len(seen) == 1, f'SIGINT lost after {solves} solves'
    assert np.isfinite(x).all()            # the step the signal interrupted still has its solution
