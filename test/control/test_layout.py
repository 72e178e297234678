"""Named QP blocks and the friction pyramid helper; the controller's blocks tile its QP."""

import types

import numpy as np
import pytest

from mtmb_ros.control.constraints import friction_pyramid
from mtmb_ros.control.layout import Blocks
from mtmb_ros.control.wbc import WbcConfig, WholeBodyController
from mtmb_ros.robot.model import load_description, start_pin


def test_blocks_are_consecutive_with_named_parts():
    b = Blocks()
    b.add('a', 6)
    b.add('feet', 12, ('left', 'right'))
    b.add('empty', 0)
    assert (b['a'], b['feet'], b['feet/right'], b['empty']) == (slice(0, 6), slice(6, 18), slice(12, 18),
                                                                slice(18, 18))
    assert len(b) == 18 and b.count('feet/left') == 6 and b.span('a', 'feet') == slice(0, 18)


def test_friction_pyramid_rows_hold_inside_the_cone_only():
    qp = types.SimpleNamespace(A=np.zeros((8, 6)), lb=np.zeros(8), ub=np.ones(8))
    friction_pyramid(qp, slice(0, 8), slice(0, 6), 0.5)
    inside = np.array([0.3, -0.4, 1.0, 0.0, 0.0, 2.0])       # |f_t| <= 0.5 f_n at both points
    outside = np.array([0.3, -0.4, 1.0, 0.0, 1.2, 2.0])      # the second point slips along y
    assert np.all(qp.A @ inside <= qp.ub) and np.all(qp.lb == -np.inf)
    assert (qp.A @ outside > qp.ub).tolist() == [False] * 6 + [True, False]


@pytest.mark.parametrize('backend,torque_limits', [('osqp', None), ('osqp', True), ('proxqp', None)])
def test_the_controller_blocks_tile_its_qp_and_the_equalities_lead(backend, torque_limits):
    desc = load_description()
    c = WholeBodyController(desc, WbcConfig(backend=backend, torque_limits=torque_limits))
    rows = sorted((s.start, s.stop) for name, s in c.qp.rows._slices.items() if '/' not in name)
    assert rows[0][0] == 0 and rows[-1][1] == c.m_rows
    assert all(a[1] == b[0] for a, b in zip(rows, rows[1:]))
    assert c.qp.rows.count('torques') == (desc.n_joints if torque_limits else 0)
    assert c.qp.cols.count('residuals') == (c.n_task if backend == 'osqp' else 0)
    c.reset(start_pin(c.model, desc, 'half_sitting'))
    c._build()
    assert np.array_equal(c.lb[:c.n_eq], c.ub[:c.n_eq])
