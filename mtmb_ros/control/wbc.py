"""TSID-style whole-body controller: an inverse-dynamics QP on the *undamaged* Talos model (Pinocchio).

Decision variables ``x = [dv (nv), foot corner forces (2 feet x 4 corners x 3), hand forces (2 x 3)]``, and
for a sparse backend (OSQP) the weighted task residuals ``e`` too. Foot forces are in each sole's frame (so the
friction pyramid rows are constant), hand forces in the wall's contact frame (tangent, up, normal toward the
robot).

Constraints (rows of ``l <= A x <= u``; the first ``n_eq`` are always equalities):
  floating-base dynamics (6), rigid foot contacts (12), for OSQP the task rows ``J dv - e = r`` (one per task
  row), joint torque limits (n, only with ``torque_limits``), joint position / velocity limits on dv (n),
  foot friction pyramids (4 per
  corner) and normal-force bounds (one per corner, which also keeps the centre of pressure inside the foot),
  hand friction pyramids and force bounds (zero while the hand is free).
Costs: CoM (xy by default), torso orientation, hand positions (high weight) or, for a hand on the wall, its
contact point (higher weight), posture, force regularisation. The task costs are ``1/2 |J dv - r|^2`` (weights
folded into J and r): ProxQP (dense) gets them condensed into ``P = J'J + diag``; OSQP gets ``1/2 |e|^2`` with
the equality rows above, the same problem written so that P is diagonal and constant and A keeps the tree
sparsity of the Jacobians (its KKT factorisation, redone every step, stays small).

Actuation: in ``open_loop`` mode (the paper's set-up, as inria_wbc ``closed_loop: false``) the controller
integrates its own (q, v) from the QP's accelerations and never reads the robot's state; its joint positions
are the position-servo targets. In closed loop it reads (q, v) from the robot each step and outputs torques.
Every public method works on plain numpy arrays; nothing here imports ROS.
"""

from dataclasses import dataclass, field, fields
from functools import lru_cache
import math
from time import perf_counter

import numpy as np

from mtmb_ros.params import from_mapping
from .qp import BACKENDS, make_solver

HANDS = ('right', 'left')


@dataclass
class WbcConfig:
    """Weights and gains (D-Reflex's starting values unless said otherwise; kd = 2 sqrt(kp))."""

    dt: float = 0.002
    open_loop: bool = True
    backend: str = 'osqp'
    qp_settings: dict = field(default_factory=dict)
    com_weight: float = 1000.0
    com_kp: float = 30.0
    com_axes: tuple = (1.0, 1.0, 0.0)          # xy only
    torso_weight: float = 0.0
    torso_kp: float = 30.0
    momentum_weight: float = 1000.0            # angular momentum (x, y) damping task (D-Reflex)
    momentum_kp: float = 30.0
    hand_weight: float = 1000.0
    hand_kp: float = 30.0
    posture_weight: float = 0.3
    posture_kp: float = 10.0
    left_arm_posture_scale: float = 1.0        # > 1 keeps the balance task from swinging the left arm
    foot_kp: float = 30.0                      # drift correction of the rigid foot contacts
    hand_contact_kp: float = 30.0
    hand_contact_weight: float = 10000.0       # hand held at its contact point (cost, see _build)
    # When a hand becomes a contact: 'touch' (at its first wall contact, held where it touched) or 'reflex'
    # (D-Reflex: at the reflex time, with the wall target as its reference and at least hand_fmin of push,
    # the reference moved to the touching pose at the first wall contact).
    hand_contact: str = 'touch'
    mu: float = 0.3
    foot_fmin: float = 5.0
    foot_fmax: float = 1500.0
    foot_corners: tuple = (0.1, -0.11, 0.069, -0.069)   # x+, x-, y+, y- of the sole (0.21 x 0.138 m)
    hand_mu: float = 0.3
    hand_fmin: float = 30.0
    hand_fmax: float = 1500.0
    hand_push: float = 30.0                    # the hand force is regularised toward this push (N)
    force_reg: float = 1e-3
    dv_reg: float = 1e-6
    limit_horizon: float = 0.02                # s: joint position limits are enforced this far ahead
    relax_on_failure: bool = True              # retry an infeasible QP without position and torque limits
    # Torque-limit rows: None = only in closed loop. Open loop never applies the QP's torques (the servos make
    # their own, clamped to the URDF efforts) and D-Reflex's TSID has no actuation bounds; these dense rows
    # were two thirds of A's nonzeros and about 40% of an OSQP step.
    torque_limits: object = None

    @classmethod
    def from_dict(cls, d):
        """Build from a mapping (a config section); unknown keys and bad values raise ``ValueError``."""
        return from_mapping(cls, d, 'controller')

    def validate(self):
        """Raise ``ValueError`` on an out-of-range value."""
        for f in fields(self):
            v = getattr(self, f.name)
            if isinstance(v, float) and not math.isfinite(v):
                raise ValueError(f'controller parameter {f.name} must be finite, got {v}')
        if not 0 < self.dt <= 0.02:
            raise ValueError(f'controller dt must be in (0, 0.02] s, got {self.dt}')
        if self.hand_contact not in ('touch', 'reflex'):
            raise ValueError("controller parameter hand_contact must be 'touch' or 'reflex', got "
                             f'{self.hand_contact!r}')
        for k in ('momentum_weight', 'momentum_kp', 'com_weight', 'torso_weight', 'hand_weight', 'posture_weight',
                  'force_reg', 'com_kp', 'torso_kp', 'hand_kp', 'posture_kp', 'foot_kp', 'hand_contact_kp',
                  'hand_contact_weight', 'mu',
                  'hand_mu'):
            if getattr(self, k) < 0:
                raise ValueError(f'controller parameter {k} must be >= 0, got {getattr(self, k)}')
        if self.torque_limits not in (None, True, False):
            raise ValueError(f'controller parameter torque_limits must be true, false or null, got '
                             f'{self.torque_limits!r}')
        if not 0 <= self.foot_fmin < self.foot_fmax or not 0 <= self.hand_fmin < self.hand_fmax:
            raise ValueError('force bounds must satisfy 0 <= fmin < fmax')


def _kd(kp):
    return 2.0 * math.sqrt(kp)


@lru_cache(maxsize=64)
def _contact_frame_cached(n):
    nrm = np.array(n)
    t1 = np.cross([0.0, 0.0, 1.0], nrm)
    t1 /= max(np.linalg.norm(t1), 1e-9)
    return np.column_stack([t1, np.cross(nrm, t1), nrm])


def _contact_frame(normal):
    """Rotation whose columns are (wall tangent, up, normal): hand forces are expressed in it."""
    return _contact_frame_cached(tuple(normal))


class WholeBodyController:
    """One controller instance; reuse it across episodes with :meth:`reset` / :meth:`set_state`."""

    def __init__(self, desc, config=None):
        import pinocchio as pin
        from mtmb_ros.robot.model import build_pin_model, HAND_FRAMES, HEAD_BODY, TORSO_BODY
        self._pin = pin
        self.cfg = config or WbcConfig()
        self.cfg.validate()
        self.desc = desc
        self.model = build_pin_model(desc)
        self.data = self.model.createData()
        self._contact_data = self.model.createData()
        self._mom_data = self.model.createData()
        m = self.model
        self.nv, self.nq, self.n = m.nv, m.nq, desc.n_joints
        jids = [m.getJointId(n) for n in desc.joint_names]
        self.q_idx = np.array([m.joints[j].idx_q for j in jids])    # desc order -> pin q index
        self.v_idx = np.array([m.joints[j].idx_v for j in jids])    # desc order -> pin v index
        self._lf = [m.getFrameId('left_sole_link'), m.getFrameId('right_sole_link')]
        self._hf = [m.getFrameId(HAND_FRAMES[h]) for h in HANDS]
        self._torso = m.getFrameId(TORSO_BODY)
        self._head = m.getFrameId(HEAD_BODY)
        self._base = m.getFrameId('base_link')
        nv, n = self.nv, self.n
        c = self.cfg
        # Task rows (weighted Jacobians and references): CoM axes of nonzero weight, torso 3, hands 3 + 3.
        w_com = math.sqrt(c.com_weight) * np.asarray(c.com_axes, dtype=float)
        self._com_rows = np.flatnonzero(w_com)
        self._w_com = w_com[self._com_rows]
        self._t_torso = len(self._com_rows)
        self._t_hand = self._t_torso + 3
        self._t_mom = self._t_hand + 6
        self.n_mom = 2 if c.momentum_weight > 0 else 0     # angular momentum about x and y (TSID mask 000110)
        self.n_task = self._t_mom + self.n_mom
        # Sparse backends (OSQP) get the task residuals as variables e = J dv - r with a unit cost and equality
        # rows: P stays diagonal and constant, A keeps the tree sparsity of the Jacobians, and the KKT factor
        # stays small. Dense backends (ProxQP) get the condensed cost J'J instead (fewer variables).
        self.lifted = not getattr(BACKENDS.get(c.backend), 'dense', False)
        ne = self.n_task if self.lifted else 0
        self.nf = 24 + 6
        self.nx = nv + self.nf + ne
        self.n_eq = 18 + ne
        # Row offsets.
        self._r_task = 18
        self.torque_rows = (not c.open_loop) if c.torque_limits is None else bool(c.torque_limits)
        self._r_tau = self.n_eq
        self._r_lim = self._r_tau + (n if self.torque_rows else 0)
        self._r_fric = self._r_lim + n
        self._r_fz = self._r_fric + 32
        self._r_hfric = self._r_fz + 8
        self._r_hbox = self._r_hfric + 8
        self.m_rows = self._r_hbox + 6
        xp, xn, yp, yn = c.foot_corners
        self._corners = np.array([[xp, yp, 0.0], [xp, yn, 0.0], [xn, yp, 0.0], [xn, yn, 0.0]])
        # Effort limits and joint limits in pin v order (actuated part).
        self._tau_max = np.empty(n)
        self._tau_max[self.v_idx - 6] = desc.effort
        self._qlo = np.empty(n)
        self._qhi = np.empty(n)
        self._vmax = np.empty(n)
        self._qlo[self.v_idx - 6] = desc.lower
        self._qhi[self.v_idx - 6] = desc.upper
        self._vmax[self.v_idx - 6] = desc.velocity
        self._posture_w = np.full(n, c.posture_weight)
        for i, name in enumerate(desc.joint_names):
            if name.startswith('arm_left'):
                self._posture_w[self.v_idx[i] - 6] *= c.left_arm_posture_scale
        # Preallocated QP matrices.
        self.P = np.zeros((self.nx, self.nx))
        self.g = np.zeros(self.nx)
        self.A = np.zeros((self.m_rows, self.nx))
        self.lb = np.zeros(self.m_rows)
        self.ub = np.zeros(self.m_rows)
        self._JcT = np.zeros((nv, self.nf))
        self._task_J = np.zeros((self.n_task, nv))     # weighted task Jacobians (rows as described above)
        self._task_r = np.zeros(self.n_task)           # and weighted reference accelerations
        self._fill_constant_rows()
        self._zero_a = np.zeros(nv)
        self._tril = np.tril_indices(nv, -1)
        self._tril6 = np.tril_indices(6, -1)
        # Work arrays of _build.
        self._e6, self._a6, self._a3 = np.zeros(6), np.zeros(6), np.zeros(3)
        self._vlo, self._vhi, self._lo, self._hi = (np.zeros(n) for _ in range(4))
        self._hand_task_rows = [slice(self._t_hand + 3 * k, self._t_hand + 3 * k + 3) for k in range(2)]
        self._w_hand, self._w_contact = math.sqrt(c.hand_weight), math.sqrt(c.hand_contact_weight)
        self._w_torso = math.sqrt(c.torso_weight)
        self._w_mom = math.sqrt(c.momentum_weight)
        self._hand_rows_set = [None, None]     # contact state the hand force rows were last set for
        self._a_com = np.zeros(3)
        self._w_com_col = self._w_com[:, None].copy()
        self._kd_foot, self._kd_hand, self._kd_contact = _kd(c.foot_kp), _kd(c.hand_kp), _kd(c.hand_contact_kp)
        self._kd_com, self._kd_torso, self._kd_posture = _kd(c.com_kp), _kd(c.torso_kp), _kd(c.posture_kp)
        # Corner wrenches in the sole frame: [f; c x f] for the four corners (constant, see _build).
        G = np.zeros((6, 12))
        for j, cj in enumerate(self._corners):
            G[:3, 3 * j:3 * j + 3] = np.eye(3)
            G[3:, 3 * j:3 * j + 3] = [[0.0, -cj[2], cj[1]], [cj[2], 0.0, -cj[0]], [-cj[1], cj[0], 0.0]]
        self._G_sole = G
        self._hand_push_g = -c.force_reg * np.array([0.0, 0.0, c.hand_push])
        # Constant part of the cost: posture and dv regularisation, force regularisation (diagonal).
        self._P_diag = np.concatenate([np.zeros(6), self._posture_w, np.full(self.nf, c.force_reg),
                                       np.ones(ne)])
        self._P_diag[:nv] += c.dv_reg
        self._diag = np.arange(self.nx)
        self.P[self._diag, self._diag] = self._P_diag
        self.relaxed_steps = 0           # control steps solved only after relaxing the limits (see step)
        self.profile = False             # accumulate seconds in self.timing: [pinocchio, QP build, solve]
        self.timing = np.zeros(3)
        P_mask, A_mask = self._sparsity()
        self.solver = make_solver(c.backend, self.nx, self.m_rows, self.n_eq, P_mask, A_mask, c.qp_settings)
        self.solver.constant_P = self.lifted      # lifted: P is the constant diagonal set above
        self.q = None
        self.v = np.zeros(nv)
        self.dv = np.zeros(nv)
        self.tau = np.zeros(n)
        self.solution = np.zeros(self.nx)     # the last step's QP solution (dv, contact forces, residuals)

    # ----------------------------------------------------------------------------------------------------
    # Set-up
    def _fill_constant_rows(self):
        c, A, nv = self.cfg, self.A, self.nv
        r = self._r_lim
        A[r:r + self.n, 6:nv] = np.eye(self.n)
        if self.lifted:
            r, nc = self._r_task, nv + self.nf
            A[r:r + self.n_task, nc:nc + self.n_task] = -np.eye(self.n_task)
        # Foot friction pyramids and fz bounds, on sole-frame corner forces.
        for k in range(8):
            col = nv + 3 * k
            rr = self._r_fric + 4 * k
            A[rr, col], A[rr, col + 2] = 1.0, -c.mu
            A[rr + 1, col], A[rr + 1, col + 2] = -1.0, -c.mu
            A[rr + 2, col + 1], A[rr + 2, col + 2] = 1.0, -c.mu
            A[rr + 3, col + 1], A[rr + 3, col + 2] = -1.0, -c.mu
            A[self._r_fz + k, col + 2] = 1.0
        self.lb[self._r_fric:self._r_fz] = -np.inf
        self.ub[self._r_fric:self._r_fz] = 0.0
        self.lb[self._r_fz:self._r_fz + 8] = c.foot_fmin / 4
        self.ub[self._r_fz:self._r_fz + 8] = c.foot_fmax / 4
        for h in range(2):
            col = nv + 24 + 3 * h
            rr = self._r_hfric + 4 * h
            A[rr, col], A[rr, col + 2] = 1.0, -c.hand_mu
            A[rr + 1, col], A[rr + 1, col + 2] = -1.0, -c.hand_mu
            A[rr + 2, col + 1], A[rr + 2, col + 2] = 1.0, -c.hand_mu
            A[rr + 3, col + 1], A[rr + 3, col + 2] = -1.0, -c.hand_mu
            A[self._r_hbox + 3 * h:self._r_hbox + 3 * h + 3, col:col + 3] = np.eye(3)
        self.lb[self._r_hfric:self._r_hbox] = -np.inf
        self.ub[self._r_hfric:self._r_hbox] = 0.0

    def _sparsity(self):
        """Structural patterns of P and A: the union of nonzeros over a few random states (generic)."""
        pin = self._pin
        rng = np.random.default_rng(0)
        A_mask = np.zeros_like(self.A, dtype=bool)
        P_mask = np.zeros_like(self.P, dtype=bool)
        saved = self.__dict__.get('_contacts')
        for _ in range(3):
            q = pin.randomConfiguration(self.model, -np.ones(self.nq) * 0.5, np.ones(self.nq) * 0.5)
            q[:3] = rng.normal(size=3)
            q[3:7] = pin.Quaternion(*rng.normal(size=4)).normalized().coeffs()
            self.reset(q)
            self.v[:] = rng.normal(size=self.nv)
            self._contacts = [True, True]
            self._hand_normal = [np.array([0.3, 0.8, 0.1]) / np.linalg.norm([0.3, 0.8, 0.1])] * 2
            self._normals_changed()
            self._build()
            A_mask |= self.A != 0
            P_mask |= self.P != 0
        self._contacts = saved if saved is not None else [False, False]
        P_mask |= np.eye(self.nx, dtype=bool)
        return P_mask, A_mask

    # ----------------------------------------------------------------------------------------------------
    # State
    def reset(self, q, v=None):
        """Start from pin configuration ``q``: every reference is set to the current pose, hands free."""
        pin = self._pin
        self.q = np.array(q, dtype=float)
        self.v = np.zeros(self.nv) if v is None else np.array(v, dtype=float)
        pin.framesForwardKinematics(self.model, self.data, self.q)
        self._foot_ref = [self.data.oMf[f].copy() for f in self._lf]
        self._torso_ref = self.data.oMf[self._torso].rotation.copy()
        self._refs_changed()
        self._hand_ref = [self.data.oMf[f].translation.copy() for f in self._hf]
        self._hand_vref = [np.zeros(3), np.zeros(3)]
        self._hand_aref = [np.zeros(3), np.zeros(3)]
        self._com_ref = pin.centerOfMass(self.model, self.data, self.q).copy()
        self._posture_ref = self.q[7:].copy()
        self._contacts = [False, False]
        self._hand_contact_ref = [np.zeros(3), np.zeros(3)]
        self._hand_normal = [np.array([0.0, 1.0, 0.0]), np.array([0.0, 1.0, 0.0])]
        self._normals_changed()
        self.solver.reset() if hasattr(self, 'solver') else None

    def get_state(self):
        """Everything that determines the future of the controller (copies), for fault-time snapshots."""
        return {
            'q': self.q.copy(), 'v': self.v.copy(),
            'foot_ref': [(f.translation.copy(), f.rotation.copy()) for f in self._foot_ref],
            'torso_ref': self._torso_ref.copy(), 'com_ref': self._com_ref.copy(),
            'hand_ref': [p.copy() for p in self._hand_ref], 'hand_vref': [p.copy() for p in self._hand_vref],
            'hand_aref': [p.copy() for p in self._hand_aref], 'posture_ref': self._posture_ref.copy(),
            'contacts': list(self._contacts), 'hand_contact_ref': [p.copy() for p in self._hand_contact_ref],
            'hand_normal': [p.copy() for p in self._hand_normal],
        }

    def set_state(self, s):
        """Restore a :meth:`get_state` snapshot; the QP solver starts cold (reproducible episodes)."""
        pin = self._pin
        self.q, self.v = s['q'].copy(), s['v'].copy()
        self._foot_ref = [pin.SE3(R.copy(), p.copy()) for p, R in s['foot_ref']]
        self._torso_ref, self._com_ref = s['torso_ref'].copy(), s['com_ref'].copy()
        self._refs_changed()
        self._hand_ref = [p.copy() for p in s['hand_ref']]
        self._hand_vref = [p.copy() for p in s['hand_vref']]
        self._hand_aref = [p.copy() for p in s['hand_aref']]
        self._posture_ref = s['posture_ref'].copy()
        self._contacts = list(s['contacts'])
        self._hand_contact_ref = [p.copy() for p in s['hand_contact_ref']]
        self._hand_normal = [p.copy() for p in s['hand_normal']]
        self._normals_changed()
        self.solver.reset()
        self.relaxed_steps = 0

    def checkpoint(self):
        """Copy what a control step changes (open loop, no contact switch in between), for :meth:`rollback`."""
        return (self.q.copy(), self.v.copy(), [p.copy() for p in self._hand_ref],
                [p.copy() for p in self._hand_vref], [p.copy() for p in self._hand_aref], self.relaxed_steps,
                list(self._contacts))

    def rollback(self, cp):
        """Go back to a :meth:`checkpoint` taken in the same episode; the QP restarts cold.

        Exact only when the next step switches a hand to contact (which restarts the QP cold as well): that is
        the only rollback a controller computing ahead needs (a first touch it did not foresee).
        """
        q, v, ref, vref, aref, relaxed, contacts = cp
        if contacts != self._contacts:
            raise ValueError('rollback across a contact switch')
        self.q, self.v = q.copy(), v.copy()
        for dst, src in ((self._hand_ref, ref), (self._hand_vref, vref), (self._hand_aref, aref)):
            for d, s in zip(dst, src):
                d[:] = s
        self.relaxed_steps = relaxed
        self.solver.reset()

    def set_hand_target(self, hand, pos, vel=None, acc=None):
        """Track world position ``pos`` (with optional reference velocity and acceleration) with ``hand``."""
        h = HANDS.index(hand)
        self._hand_ref[h][:] = pos
        self._hand_vref[h][:] = 0.0 if vel is None else vel
        self._hand_aref[h][:] = 0.0 if acc is None else acc

    def set_hand_contact(self, hand, normal, ref=None):
        """Switch ``hand`` to a unilateral contact; ``normal`` points to the robot.

        The contact is held at ``ref`` (world), or at the hand's current model position when None.
        """
        h = HANDS.index(hand)
        if self._contacts[h]:
            return
        self._hand_contact_ref[h] = self._model_hand_position(h) if ref is None else np.array(ref, dtype=float)
        self._hand_normal[h] = np.asarray(normal, dtype=float) / np.linalg.norm(normal)
        self._normals_changed()
        self._contacts[h] = True
        # The QP changes a lot at a switch (a force appears, a task becomes a contact): restart it cold. This also
        # makes the QP state after a switch independent of the steps before it, which lets a controller that
        # computed steps ahead (rollback) answer a touch exactly as a step-by-step one does.
        self.solver.reset()

    def move_hand_contact(self, hand):
        """Move the reference of ``hand``'s contact to its current model position (its first wall touch).

        The QP restarts cold, as at a contact switch (same reason: exact rollbacks, see :meth:`set_hand_contact`).
        """
        h = HANDS.index(hand)
        if not self._contacts[h]:
            raise ValueError(f'{hand} hand is not in contact')
        self._hand_contact_ref[h] = self._model_hand_position(h)
        self.solver.reset()

    def _model_hand_position(self, h):
        # Its own data: the step's kinematics (head height, hand positions) must stay as the QP saw them.
        self._pin.framesForwardKinematics(self.model, self._contact_data, self.q)
        return self._contact_data.oMf[self._hf[h]].translation.copy()

    def in_contact(self, hand):
        return self._contacts[HANDS.index(hand)]

    def hand_position(self, hand):
        """World position of ``hand`` in the controller's own model."""
        return self.data.oMf[self._hf[HANDS.index(hand)]].translation.copy()

    @property
    def head_height(self):
        return float(self.data.oMf[self._head].translation[2])

    @property
    def base_height(self):
        return float(self.q[2])

    def joint_positions(self):
        """Joint positions in description order (the position-servo targets)."""
        return self.q[self.q_idx]

    # ----------------------------------------------------------------------------------------------------
    # Control step
    def _build(self):
        # Called at every control period: numpy views and in-place operations on preallocated arrays, no
        # per-step allocation beyond Pinocchio's own returns (see bench/control_step.py).
        pin, model, data, c = self._pin, self.model, self.data, self.cfg
        q, v, nv, n = self.q, self.v, self.nv, self.n
        LWA, LOCAL = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED, pin.ReferenceFrame.LOCAL
        prof = self.profile
        if prof:
            tp0 = perf_counter()
        pin.computeAllTerms(model, data, q, v)
        pin.updateFramePlacements(model, data)
        M = data.M
        # CRBA fills the upper triangle only; the QP reads the base rows, whose missing part is the 6 x 6 block.
        M[self._tril6] = M.T[self._tril6]
        h = data.nle
        # Drifts (dJ v) from a zero-acceleration pass.
        pin.forwardKinematics(model, data, q, v, self._zero_a)
        if prof:
            tp1 = perf_counter()
            self.timing[0] += tp1 - tp0
        A, lb, ub, JcT, g = self.A, self.lb, self.ub, self._JcT, self.g
        task_J, task_r = self._task_J, self._task_r
        oMf = data.oMf
        # Feet: rigid 6-D contacts, forces at the four sole corners (in the sole frame, so that the corner
        # wrench map is constant in the local frame: J_local' G).
        kp, kd = c.foot_kp, self._kd_foot
        e, a6 = self._e6, self._a6
        for k, fid in enumerate(self._lf):
            r0 = 6 + 6 * k
            A[r0:r0 + 6, :nv] = pin.getFrameJacobian(model, data, fid, LWA)
            np.matmul(pin.getFrameJacobian(model, data, fid, LOCAL).T, self._G_sole, out=JcT[:, 12 * k:12 * k + 12])
            pose = oMf[fid]
            np.subtract(pose.translation, self._foot_p[k], out=e[:3])
            np.matmul(self._foot_R[k], pin.log3(self._foot_RT[k] @ pose.rotation), out=e[3:])
            # a = -kp e - kd vel - drift
            np.multiply(-kd, pin.getFrameVelocity(model, data, fid, LWA).vector, out=a6)
            a6 -= pin.getFrameClassicalAcceleration(model, data, fid, LWA).vector
            a6 -= kp * e
            lb[r0:r0 + 6] = a6
            ub[r0:r0 + 6] = a6
        # Hands: position tasks while free, unilateral contacts once they touch.
        a3 = self._a3
        for k, fid in enumerate(self._hf):
            J = pin.getFrameJacobian(model, data, fid, LWA)[:3]
            p = oMf[fid].translation
            vel = pin.getFrameVelocity(model, data, fid, LWA).linear
            drift = pin.getFrameClassicalAcceleration(model, data, fid, LWA).linear
            tr = self._hand_task_rows[k]
            np.matmul(J.T, self._hand_R[k], out=JcT[:, 24 + 3 * k:27 + 3 * k])
            if self._contacts[k]:
                # The contact's motion is a high-weight cost, not an equality: with both feet rigid, a rigid
                # hand closes a kinematic loop that joint and torque limits can make infeasible.
                kp, w = c.hand_contact_kp, self._w_contact
                np.subtract(p, self._hand_contact_ref[k], out=a3)
                a3 *= -kp
                a3 -= self._kd_contact * vel
            else:
                kp, w = c.hand_kp, self._w_hand
                np.subtract(p, self._hand_ref[k], out=a3)
                a3 *= -kp
                a3 -= self._kd_hand * (vel - self._hand_vref[k])
                a3 += self._hand_aref[k]
            a3 -= drift
            np.multiply(w, J, out=task_J[tr])
            np.multiply(w, a3, out=task_r[tr])
            if self._contacts[k] != self._hand_rows_set[k]:       # force bounds change with the contact only
                self._set_hand_force_rows(k)
        # Dynamics: M dv + h = S' tau + Jc' f; base rows are equalities, actuated rows are torque bounds.
        nc = nv + self.nf
        A[:6, :nv] = M[:6]
        np.negative(JcT[:6], out=A[:6, nv:nc])
        np.negative(h[:6], out=lb[:6])
        ub[:6] = lb[:6]
        if self.torque_rows:
            r = self._r_tau
            M[self._tril] = M.T[self._tril]
            A[r:r + n, :nv] = M[6:]
            np.negative(JcT[6:], out=A[r:r + n, nv:nc])
            np.subtract(-self._tau_max, h[6:], out=lb[r:r + n])
            np.subtract(self._tau_max, h[6:], out=ub[r:r + n])
        # Joint limits over a short horizon, and velocity limits, as bounds on dv.
        H, idt = c.limit_horizon, 1.0 / c.dt
        qa, va = q[7:], v[6:]
        vlo, vhi, lo, hi = self._vlo, self._vhi, self._lo, self._hi
        np.subtract(-self._vmax, va, out=vlo)
        vlo *= idt
        np.subtract(self._vmax, va, out=vhi)
        vhi *= idt
        # 2 (q_lim - q - H v) / H^2, capped by the velocity limits
        np.multiply(H, va, out=lo)
        lo += qa
        np.subtract(self._qhi, lo, out=hi)
        np.subtract(self._qlo, lo, out=lo)
        lo *= 2.0 / H ** 2
        hi *= 2.0 / H ** 2
        np.maximum(lo, vlo, out=lo)
        np.minimum(hi, vhi, out=hi)
        r = self._r_lim
        np.minimum(lo, hi, out=lb[r:r + n])
        np.maximum(hi, lo, out=ub[r:r + n])
        # CoM (weighted axes): its velocity and drift from the zero-acceleration pass above (no second
        # kinematics pass).
        pin.centerOfMass(model, data, pin.KinematicLevel.ACCELERATION, False)
        a_com, ci, w = self._a_com, self._com_rows, self._w_com
        np.subtract(data.com[0], self._com_ref, out=a_com)
        a_com *= -c.com_kp
        a_com -= self._kd_com * data.vcom[0]
        a_com -= data.acom[0]
        nc_ = len(ci)
        np.multiply(self._w_com_col, data.Jcom[ci], out=task_J[:nc_])
        np.multiply(w, a_com[ci], out=task_r[:nc_])
        # Torso orientation.
        Rt = oMf[self._torso].rotation
        kp, ws, t0 = c.torso_kp, self._w_torso, self._t_torso
        np.multiply(ws, pin.getFrameJacobian(model, data, self._torso, LWA)[3:], out=task_J[t0:t0 + 3])
        np.matmul(self._torso_ref, pin.log3(self._torso_RT @ Rt), out=a3)
        a3 *= -kp
        a3 -= self._kd_torso * pin.getFrameVelocity(model, data, self._torso, LWA).angular
        a3 -= pin.getFrameClassicalAcceleration(model, data, self._torso, LWA).angular
        np.multiply(ws, a3, out=task_r[t0:t0 + 3])
        if self.n_mom:
            # Angular momentum about the CoM damped toward zero (TSID TaskMEquality: dL = -kp L), x and y only.
            md = self._mom_data        # its own data: this pass redoes the kinematics the QP rows read
            pin.computeCentroidalMapTimeVariation(model, md, q, v)
            Ag, dAg, t0 = md.Ag, md.dAg, self._t_mom
            np.multiply(self._w_mom, Ag[3:5], out=task_J[t0:t0 + 2])
            np.multiply(-c.momentum_kp, Ag[3:5] @ v, out=task_r[t0:t0 + 2])
            task_r[t0:t0 + 2] -= dAg[3:5] @ v
            task_r[t0:t0 + 2] *= self._w_mom
        # Cost: tasks, posture (the diagonal of P is constant, see __init__), force regularisation.
        kp = c.posture_kp
        gp = g[6:nv]
        np.subtract(qa, self._posture_ref, out=gp)
        gp *= kp
        gp += self._kd_posture * va
        gp *= self._posture_w
        if self.lifted:
            # Task residuals e = J dv - r as variables: rows J dv - e = r, cost 1/2 |e|^2.
            r = self._r_task
            A[r:r + self.n_task, :nv] = task_J
            lb[r:r + self.n_task] = task_r
            ub[r:r + self.n_task] = task_r
        else:
            P = self.P
            np.matmul(task_J.T, task_J, out=P[:nv, :nv])
            P[self._diag[:nv], self._diag[:nv]] += self._P_diag[:nv]
            g[:6] = 0.0
            g[:nv] -= task_J.T @ task_r
        if prof:
            self.timing[1] += perf_counter() - tp1

    def _set_hand_force_rows(self, k):
        """Force bounds and push of hand ``k``: free (zero force) or in contact (unilateral push)."""
        c, col = self.cfg, self.nv + 24 + 3 * k
        hb = slice(self._r_hbox + 3 * k, self._r_hbox + 3 * k + 3)
        if self._contacts[k]:
            self.lb[hb] = (-np.inf, -np.inf, c.hand_fmin)
            self.ub[hb] = (np.inf, np.inf, c.hand_fmax)
            self.g[col:col + 3] = self._hand_push_g
        else:
            self.lb[hb] = self.ub[hb] = 0.0
            self.g[col:col + 3] = 0.0
        self._hand_rows_set[k] = self._contacts[k]

    def _refs_changed(self):
        """Cache the foot and torso references as plain arrays (an SE3 attribute read costs about 0.5 us)."""
        self._foot_p = [f.translation.copy() for f in self._foot_ref]
        self._foot_R = [f.rotation.copy() for f in self._foot_ref]
        self._foot_RT = [R.T.copy() for R in self._foot_R]
        self._torso_RT = self._torso_ref.T.copy()

    def _normals_changed(self):
        """Recompute the hands' contact frames (wall tangent, up, normal) after a change of normal."""
        self._hand_R = [_contact_frame(nrm) for nrm in self._hand_normal]

    def step(self, q_meas=None, v_meas=None):
        """One control period. Returns True on success; False if the QP failed (the state is then unchanged).

        In closed loop, ``q_meas`` / ``v_meas`` are the robot's state in Pinocchio convention.
        """
        pin, c = self._pin, self.cfg
        if not c.open_loop:
            if q_meas is None or v_meas is None:
                raise ValueError('closed-loop control needs the measured state')
            self.q[:] = q_meas
            self.v[:] = v_meas
        self._build()
        if self.profile:
            t0 = perf_counter()
            x, ok = self.solver.solve(self.P, self.g, self.A, self.lb, self.ub)
            self.timing[2] += perf_counter() - t0
        else:
            x, ok = self.solver.solve(self.P, self.g, self.A, self.lb, self.ub)
        if not ok and c.relax_on_failure:
            # A joint at its position limit at full speed asks for a deceleration that the torque limits
            # cannot give: the QP is infeasible. Keep the velocity limits only and let the simulated
            # servos enforce the torque limits (they clamp to the URDF efforts anyway); count the step.
            n, r, t = self.n, self._r_lim, self._r_tau
            self.lb[r:r + n], self.ub[r:r + n] = self._vlo, self._vhi
            if self.torque_rows:
                self.lb[t:t + n], self.ub[t:t + n] = -np.inf, np.inf
            x, ok = self.solver.solve(self.P, self.g, self.A, self.lb, self.ub)
            self.relaxed_steps += ok
        if not ok:
            return False
        nv = self.nv
        self.solution[:] = x
        self.dv[:] = x[:nv]
        self.v += c.dt * self.dv
        self.q = pin.integrate(self.model, self.q, c.dt * self.v)
        return True

    def torques(self):
        """Joint torques of the last step, in description order: tau = M_a dv + h_a - J_a' f (actuated rows)."""
        M, nv, nc, x = self.data.M, self.nv, self.nv + self.nf, self.solution
        M[self._tril] = M.T[self._tril]       # _build completes only the rows it needs
        self.tau[:] = M[6:] @ x[:nv] - self._JcT[6:] @ x[nv:nc] + self.data.nle[6:]
        return self.tau[self.v_idx - 6]
