"""QP backends: the same small problem gives the same answer; bad data fails without raising."""

import numpy as np
import pytest

from mtmb_ros.control.qp import make_solver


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
