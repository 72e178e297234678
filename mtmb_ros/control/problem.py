"""The controller's QP problem: its named blocks and the structural sparsity of its matrices.

Which blocks of rows, variables and task rows a configuration has, and the patterns of P and A, fixed at
construction so that OSQP updates them in place.
"""

from typing import Any, Tuple

import numpy as np

from .config import WbcConfig
from .layout import Blocks
from .tasks import com_weights

HANDS = ('right', 'left')
FEET = ('left_sole', 'right_sole')


def qp_blocks(cfg: WbcConfig, nv: int, n: int, lifted: bool, torque_rows: bool) -> Tuple[Blocks, Blocks, Blocks]:
    """Named blocks of A's rows, of x, and of the task rows (the order is the QP's) for ``cfg``.

    ``nv``: the model's velocity dimension, ``n``: its joints, ``lifted``: the task residuals are variables (a
    sparse backend), ``torque_rows``: joint torque limits are rows.
    """
    tasks = Blocks()
    tasks.add('com', len(com_weights(cfg)[0]))
    tasks.add('torso', 3 if cfg.torso_weight > 0 else 0)     # weight 0 (D-Reflex's): no rows
    tasks.add('hands', 6, HANDS)
    tasks.add('hand_rot', 6 if cfg.hand_orientation_weight > 0 else 0, HANDS)   # D-Reflex's SE3 rows
    tasks.add('momentum', 2 if cfg.momentum_weight > 0 else 0)     # angular, x and y (TSID mask 000110)
    ne = len(tasks) if lifted else 0
    rows, cols = Blocks(), Blocks()
    rows.add('dynamics', 6)
    rows.add('feet', 12, FEET)
    rows.add('tasks', ne)
    rows.add('torques', n if torque_rows else 0)
    rows.add('limits', n)
    rows.add('foot_friction', 32, FEET)
    rows.add('foot_fz', 8, FEET)
    # A point hand contact has one force (3 variables, 4 pyramid rows, a 3-row box); a rigid one (D-Reflex's
    # TSID Contact6d) four corner forces of its patch, a normal bound per corner and its 6 motion rows, which
    # are equalities in contact and free rows otherwise (so they sit among the inequalities).
    rigid = cfg.hand_contact_type == 'rigid'
    rows.add('hand_friction', 2 * (16 if rigid else 4), HANDS)
    rows.add('hand_force', 2 * (4 if rigid else 3), HANDS)
    rows.add('hand_contact', 12 if rigid else 0, HANDS)
    cols.add('dv', nv)
    cols.add('foot_forces', 24, FEET)
    cols.add('hand_forces', 2 * (12 if rigid else 3), HANDS)
    cols.add('residuals', ne)
    return rows, cols, tasks


def sparsity(ctl: Any) -> Tuple[np.ndarray, np.ndarray]:
    """Structural patterns of P and A of a :class:`~.wbc.WholeBodyController` (its set-up).

    The union of nonzeros over a few random states (generic); the controller is left reset to the last of
    them, hands free.
    """
    pin = ctl._pin
    rng = np.random.default_rng(0)
    A_mask = np.zeros_like(ctl.A, dtype=bool)
    P_mask = np.zeros_like(ctl.P, dtype=bool)
    for _ in range(3):
        q = pin.randomConfiguration(ctl.model, -np.ones(ctl.nq) * 0.5, np.ones(ctl.nq) * 0.5)
        q[:3] = rng.normal(size=3)
        q[3:7] = pin.Quaternion(*rng.normal(size=4)).normalized().coeffs()
        ctl.reset(q)
        ctl.v[:] = rng.normal(size=ctl.nv)
        ctl._build()                    # hands free: a rigid contact's hand writes its task rows only then
        A_mask |= ctl.A != 0
        P_mask |= ctl.P != 0
        for hand in ctl.hands:
            hand.contact = True
            hand.set_normal(np.array([0.3, 0.8, 0.1]) / np.linalg.norm([0.3, 0.8, 0.1]))
        ctl._build()
        A_mask |= ctl.A != 0
        P_mask |= ctl.P != 0
    for hand in ctl.hands:
        hand.contact = False
    P_mask |= np.eye(ctl.nx, dtype=bool)
    return P_mask, A_mask
