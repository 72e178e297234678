"""TSID-style whole-body controller: an inverse-dynamics QP on the *undamaged* Talos model (Pinocchio).

Decision variables ``x = [dv (nv), foot corner forces (2 feet x 4 corners x 3), hand forces (2 x 3)]``, and
for a sparse backend (OSQP) the weighted task residuals ``e`` too. Foot forces are in each sole's frame (so the
friction pyramid rows are constant), hand forces in the wall's contact frame (tangent, up, normal toward the
robot).

Constraints (rows of ``l <= A x <= u``; the first ``n_eq`` are always equalities), as named blocks (see
:func:`.problem.qp_blocks`): floating-base dynamics (6), rigid foot contacts (12), for OSQP the task
rows ``J dv - e = r`` (one per task row), joint torque limits (n, only with ``torque_limits``), joint position /
velocity limits on dv (n), foot friction pyramids (4 per corner) and normal-force bounds (one per corner, which
also keeps the centre of pressure inside the foot), hand friction pyramids and force bounds (zero while the hand
is free), and with rigid hand contacts (``hand_contact_type: rigid``) the hands' 6-D motion rows (equalities in
contact, unbounded while free).
Costs: CoM (xy by default), torso orientation, angular momentum, hand positions (high weight) or, for a hand on
the wall, its contact point (higher weight), posture, force regularisation. The task costs are
``1/2 |J dv - r|^2`` (weights folded into J and r): ProxQP (dense) gets them condensed into ``P = J'J + diag``;
OSQP gets ``1/2 |e|^2`` with the equality rows above, the same problem written so that P is diagonal and constant
and A keeps the tree sparsity of the Jacobians (its KKT factorisation, redone every step, stays small).
Each task and constraint is a small object of :mod:`.tasks` or :mod:`.constraints` that fills its own blocks
of the preallocated arrays; a control step brings the model to the step's state and updates them in turn.

Actuation: in ``open_loop`` mode (the paper's set-up, as inria_wbc ``closed_loop: false``) the controller
integrates its own (q, v) from the QP's accelerations and never reads the robot's state; its joint positions
are the position-servo targets. In closed loop it reads (q, v) from the robot each step and outputs torques.
Every public method works on plain numpy arrays; nothing here imports ROS.
"""

from time import perf_counter
from typing import Any, Callable, List, Optional, Tuple

import numpy as np
from numpy.typing import ArrayLike

from mtmb_ros.robot.model import build_pin_model, HAND_FRAMES, HEAD_BODY, RobotDescription, TORSO_BODY
from .config import WbcConfig
from .constraints import Dynamics, JointLimits
from .layout import Block, QPArrays
from .problem import FEET, HANDS, qp_blocks, sparsity
from .qp import BACKENDS, make_solver
from .state import ControllerState
from .tasks import ComTask, FootContact, Hand, MomentumTask, PostureTask, rotation_xyz, TorsoTask

MIRROR_Y = np.diag([1.0, -1.0, 1.0])      # the left side's image of a right-side orientation: M R M


class WholeBodyController:
    """One controller instance; reuse it across episodes with :meth:`reset` / :meth:`set_state`."""

    def __init__(self, desc: RobotDescription, config: Optional[WbcConfig] = None) -> None:
        import pinocchio as pin
        self._pin = pin
        self.cfg = c = config or WbcConfig()
        self.cfg.validate()
        self.desc = desc
        self.model = m = build_pin_model(desc)
        self.data = self.model.createData()
        self._contact_data = self.model.createData()
        self.nv, self.nq, self.n = m.nv, m.nq, desc.n_joints
        jids = [m.getJointId(n) for n in desc.joint_names]
        self.q_idx = np.array([m.joints[j].idx_q for j in jids])    # desc order -> pin q index
        self.v_idx = np.array([m.joints[j].idx_v for j in jids])    # desc order -> pin v index
        self._hf = [m.getFrameId(HAND_FRAMES[h]) for h in HANDS]
        self._head = m.getFrameId(HEAD_BODY)
        self._head_pose = self.data.oMf[self._head]     # a reference into the data (follows its updates)
        # Sparse backends (OSQP) get the task residuals as variables e = J dv - r with a unit cost and equality
        # rows: P stays diagonal and constant, A keeps the tree sparsity of the Jacobians, and the KKT factor
        # stays small. Dense backends (ProxQP) get the condensed cost J'J instead (fewer variables).
        self.lifted = not getattr(BACKENDS.get(c.backend), 'dense', False)
        self.torque_rows = (not c.open_loop) if c.torque_limits is None else bool(c.torque_limits)
        self.qp = qp = QPArrays(*qp_blocks(c, self.nv, self.n, self.lifted, self.torque_rows), self.nv, self.lifted)
        self.n_task, self.n_mom = len(qp.task_rows), qp.task_rows.count('momentum')
        self.nx, self.m_rows, self.nf = len(qp.cols), len(qp.rows), qp.JcT.shape[1]
        self.n_eq = qp.rows['tasks'].stop
        self.P, self.g, self.A, self.lb, self.ub = qp.P, qp.g, qp.A, qp.lb, qp.ub
        self._lb_tasks, self._ub_tasks = qp.lb[qp.rows['tasks']], qp.ub[qp.rows['tasks']]
        if self.lifted:
            self.A[qp.rows['tasks'], qp.cols['residuals']] = -np.eye(self.n_task)
        # Effort limits, joint limits and posture weights in pin v order (actuated part).
        va = self.v_idx - 6
        tau_max, qlo, qhi, vmax, posture_w = (np.empty(self.n) for _ in range(5))
        tau_max[va], qlo[va], qhi[va], vmax[va] = desc.effort, desc.lower, desc.upper, desc.velocity
        posture_w[:] = c.posture_weight
        for i, name in enumerate(desc.joint_names):
            if name.startswith('arm_left'):
                posture_w[va[i]] *= c.left_arm_posture_scale
        # The tasks and constraints, in the order a control step fills them (see _build).
        ctx = (pin, m, self.data, qp)
        self.feet = [FootContact(*ctx, f, m.getFrameId(f + '_link'), c) for f in FEET]
        self.hands = [Hand(*ctx, h, fid, c) for h, fid in zip(HANDS, self._hf)]
        self.dynamics = Dynamics(self.data, qp, tau_max, self.torque_rows)
        self.limits = JointLimits(qp, qlo, qhi, vmax, c)
        self.com = ComTask(*ctx, c)
        self.torso = TorsoTask(*ctx, m.getFrameId(TORSO_BODY), c)
        self.momentum = MomentumTask(self.data, qp, c) if self.n_mom else None
        self.posture = PostureTask(qp, posture_w, c)
        self.blocks: List[Block] = [*self.feet, *self.hands, self.dynamics, self.limits, self.com, self.torso,
                                    *([self.momentum] if self.momentum else []), self.posture]
        # Constant part of the cost: posture and dv regularisation, force regularisation (diagonal).
        self._P_diag = np.concatenate([np.zeros(6), posture_w, np.full(self.nf, c.force_reg),
                                       np.ones(self.nx - self.nv - self.nf)])
        self._P_diag[:self.nv] += c.dv_reg
        self._diag = np.arange(self.nx)
        self.P[self._diag, self._diag] = self._P_diag
        self._tril = np.tril_indices(self.nv, -1)
        self.relaxed_steps = 0           # control steps solved only after relaxing the limits (see step)
        self.profile = False             # accumulate seconds in self.timing: [pinocchio, QP build, solve]
        self.clock: Callable[[], float] = perf_counter     # the profile's clock (time.thread_time: CPU time)
        self.timing = np.zeros(3)
        P_mask, A_mask = sparsity(self)
        self.solver = make_solver(c.backend, self.nx, self.m_rows, self.n_eq, P_mask, A_mask, c.qp_settings,
                                  c.qp_scaling, c.qp_iteration_cap, c.qp_warm_start)
        self.solver.constant_P = self.lifted      # lifted: P is the constant diagonal set above
        self.q: np.ndarray = None  # type: ignore[assignment]  # None until reset(), which every use follows
        self.v = np.zeros(self.nv)
        self.dv = np.zeros(self.nv)
        self._dt_x = np.zeros(self.nv)         # dt dv, then dt v: the integration's step, preallocated
        self.tau = np.zeros(self.n)
        self.solution = np.zeros(self.nx)     # the last step's QP solution (dv, contact forces, residuals)

    # ---- State -----------------------------------------------------------------------------------------
    def reset(self, q: ArrayLike, v: Optional[ArrayLike] = None) -> None:
        """Start from pin configuration ``q``: every reference is set to the current pose, hands free."""
        pin = self._pin
        self.q = np.array(q, dtype=float)
        self.v = np.zeros(self.nv) if v is None else np.array(v, dtype=float)
        pin.framesForwardKinematics(self.model, self.data, self.q)
        for foot in self.feet:
            foot.set_reference(self.data.oMf[foot.frame].copy())
        self.torso.set_reference(self.data.oMf[self.torso.frame].rotation.copy())
        for hand in self.hands:
            pose = self.data.oMf[hand.frame]
            hand.reset(pose.translation, pose.rotation)
        self.com.ref = pin.centerOfMass(self.model, self.data, self.q).copy()
        self.posture.ref = self.q[7:].copy()
        self.solver.reset() if hasattr(self, 'solver') else None

    def get_state(self) -> ControllerState:
        """Everything that determines the future of the controller (copies), for fault-time snapshots."""
        hs = self.hands
        return {
            'q': self.q.copy(), 'v': self.v.copy(),
            'foot_ref': [(f.ref.translation.copy(), f.ref.rotation.copy()) for f in self.feet],
            'torso_ref': self.torso.ref.copy(), 'com_ref': self.com.ref.copy(),
            'hand_ref': [h.ref.copy() for h in hs], 'hand_vref': [h.vref.copy() for h in hs],
            'hand_aref': [h.aref.copy() for h in hs], 'posture_ref': self.posture.ref.copy(),
            'contacts': [h.contact for h in hs], 'hand_contact_ref': [h.contact_ref.copy() for h in hs],
            'hand_normal': [h.normal.copy() for h in hs],
            'hand_rot_ref': [(h.rot_ref.copy(), h.contact_rot_ref.copy()) for h in hs],
        }

    def set_state(self, s: ControllerState) -> None:
        """Restore a :meth:`get_state` snapshot; the QP solver starts cold (reproducible episodes)."""
        pin = self._pin
        self.q, self.v = s['q'].copy(), s['v'].copy()
        for foot, (p, R) in zip(self.feet, s['foot_ref']):
            foot.set_reference(pin.SE3(R.copy(), p.copy()))
        self.torso.set_reference(s['torso_ref'].copy())
        self.com.ref = s['com_ref'].copy()
        for k, h in enumerate(self.hands):
            h.ref, h.vref, h.aref = s['hand_ref'][k].copy(), s['hand_vref'][k].copy(), s['hand_aref'][k].copy()
            h.contact, h.contact_ref = s['contacts'][k], s['hand_contact_ref'][k].copy()
            h.set_normal(s['hand_normal'][k].copy())
            h.set_orientation(*s['hand_rot_ref'][k])
        self.posture.ref = s['posture_ref'].copy()
        self.solver.reset()
        self.relaxed_steps = 0

    def checkpoint(self) -> Tuple[Any, ...]:
        """Copy what a control step changes (open loop, no contact switch in between), for :meth:`rollback`."""
        hs = self.hands
        return (self.q.copy(), self.v.copy(), [h.ref.copy() for h in hs], [h.vref.copy() for h in hs],
                [h.aref.copy() for h in hs], self.relaxed_steps, [h.contact for h in hs])

    def rollback(self, cp: Tuple[Any, ...]) -> None:
        """Go back to a :meth:`checkpoint` taken in the same episode; the QP restarts cold.

        Exact only when the next step switches a hand to contact (which restarts the QP cold as well): that is
        the only rollback a controller computing ahead needs (a first touch it did not foresee).
        """
        q, v, ref, vref, aref, relaxed, contacts = cp
        if contacts != [h.contact for h in self.hands]:
            raise ValueError('rollback across a contact switch')
        self.q, self.v = q.copy(), v.copy()
        for k, h in enumerate(self.hands):
            h.ref[:], h.vref[:], h.aref[:] = ref[k], vref[k], aref[k]
        self.relaxed_steps = relaxed
        self.solver.reset()

    def set_hand_target(self, hand: str, pos: ArrayLike, vel: Optional[ArrayLike] = None,
                        acc: Optional[ArrayLike] = None) -> None:
        """Track world position ``pos`` (with optional reference velocity and acceleration) with ``hand``."""
        h = self.hands[HANDS.index(hand)]
        h.ref[:] = pos
        h.vref[:] = 0.0 if vel is None else vel
        h.aref[:] = 0.0 if acc is None else acc

    def set_hand_contact(self, hand: str, normal: ArrayLike, ref: Optional[ArrayLike] = None,
                         rot: Optional[ArrayLike] = None) -> None:
        """Switch ``hand`` to a unilateral contact; ``normal`` points to the robot.

        The contact is held at ``ref`` (world), or at the hand's current model position when None, and (rigid or
        oriented hands) with the world orientation ``rot``, or the hand's orientation at the switch when None.
        """
        k = HANDS.index(hand)
        h = self.hands[k]
        if h.contact:
            return
        pos, here = self._model_hand_pose(k)
        h.contact_ref = pos if ref is None else np.array(ref, dtype=float)
        h.set_orientation(h.rot_ref, here if rot is None else rot)
        h.set_normal(np.asarray(normal, dtype=float) / np.linalg.norm(normal))
        h.contact = True
        # The QP changes a lot at a switch (a force appears, a task becomes a contact): restart it cold. This also
        # makes the QP state after a switch independent of the steps before it, which lets a controller that
        # computed steps ahead (rollback) answer a touch exactly as a step-by-step one does.
        self.solver.reset()

    def reflex_rotation(self, hand: str) -> Optional[np.ndarray]:
        """Return the world orientation of ``hand``'s reflex contact (``hand_reflex_rpy``), or None when unset.

        D-Reflex's convention, R = Rx(roll) Ry(pitch) Rz(yaw), for the right hand; the left hand gets the mirror
        image in y (M R M with M = diag(1, -1, 1)), the same pose on its side.
        """
        rpy = self.cfg.hand_reflex_rpy
        if rpy is None:
            return None
        R = rotation_xyz(rpy)
        return MIRROR_Y @ R @ MIRROR_Y if hand == 'left' else R

    def move_hand_contact(self, hand: str) -> None:
        """Move the reference of ``hand``'s contact to its current model position (its first wall touch).

        The QP restarts cold, as at a contact switch (same reason: exact rollbacks, see :meth:`set_hand_contact`).
        """
        k = HANDS.index(hand)
        if not self.hands[k].contact:
            raise ValueError(f'{hand} hand is not in contact')
        h = self.hands[k]
        h.contact_ref, rot = self._model_hand_pose(k)
        h.set_orientation(h.rot_ref, rot)        # D-Reflex: the contact reference becomes the touching pose
        self.solver.reset()

    def _model_hand_pose(self, h: int) -> Tuple[np.ndarray, np.ndarray]:
        # Its own data: the step's kinematics (head height, hand positions) must stay as the QP saw them.
        self._pin.framesForwardKinematics(self.model, self._contact_data, self.q)
        pose = self._contact_data.oMf[self._hf[h]]
        return pose.translation.copy(), pose.rotation.copy()

    def in_contact(self, hand: str) -> bool:
        return self.hands[HANDS.index(hand)].contact

    def hand_position(self, hand: str) -> np.ndarray:
        """World position of ``hand`` in the controller's own model."""
        return self.data.oMf[self._hf[HANDS.index(hand)]].translation.copy()

    @property
    def head_height(self) -> float:
        return float(self._head_pose.translation[2])

    @property
    def base_height(self) -> float:
        return float(self.q[2])

    def joint_positions(self) -> np.ndarray:
        """Joint positions in description order (the position-servo targets)."""
        return self.q[self.q_idx]

    # ---- Control step ----------------------------------------------------------------------------------
    def _build(self) -> None:
        # Called at every control period: the model's data brought to the step's state, then every task and constraint
        # fills its blocks in place (no per-step allocation beyond Pinocchio's own returns, see bench/control_step.py).
        pin, model, data, q, v = self._pin, self.model, self.data, self.q, self.v
        prof = self.profile
        if prof:
            tp0 = self.clock()
        pin.computeAllTerms(model, data, q, v)
        pin.updateFramePlacements(model, data)
        # computeAllTerms' pass runs at zero joint acceleration: its accelerations are the drifts (dJ v), bit for
        # bit those of forwardKinematics(q, v, 0), and the momentum task's drift dAg v follows from them.
        if self.momentum is not None:
            pin.computeCentroidalMomentumTimeVariation(model, data)
        if prof:
            tp1 = self.clock()
            self.timing[0] += tp1 - tp0
        for block in self.blocks:
            block.update(q, v)
        qp = self.qp
        if self.lifted:
            # Task residuals e = J dv - r as variables: rows J dv - e = r (the tasks wrote A and lb), cost 1/2 |e|^2.
            self._ub_tasks[:] = self._lb_tasks
        else:
            P, g, task_J, nv = qp.P, qp.g, qp.task_J, self.nv
            np.matmul(task_J.T, task_J, out=P[:nv, :nv])
            P[self._diag[:nv], self._diag[:nv]] += self._P_diag[:nv]
            g[:6] = 0.0
            g[:nv] -= task_J.T @ qp.task_r
        if prof:
            self.timing[1] += self.clock() - tp1

    def step(self, q_meas: Optional[ArrayLike] = None, v_meas: Optional[ArrayLike] = None) -> bool:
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
            t0 = self.clock()
            x, ok = self.solver.solve(self.P, self.g, self.A, self.lb, self.ub)
            self.timing[2] += self.clock() - t0
        else:
            x, ok = self.solver.solve(self.P, self.g, self.A, self.lb, self.ub)
        if not ok and c.relax_on_failure:
            # A joint at its position limit at full speed asks for a deceleration that the torque limits
            # cannot give: the QP is infeasible. Keep the velocity limits only and let the simulated
            # servos enforce the torque limits (they clamp to the URDF efforts anyway); count the step.
            self.limits.relax()
            self.dynamics.relax()
            x, ok = self.solver.solve(self.P, self.g, self.A, self.lb, self.ub)
            self.relaxed_steps += ok
        if not ok:
            return False
        nv = self.nv
        self.solution[:] = x
        self.dv[:] = x[:nv]
        self.v += np.multiply(self.dv, c.dt, out=self._dt_x)
        self.q = pin.integrate(self.model, self.q, np.multiply(self.v, c.dt, out=self._dt_x))
        return True

    def torques(self) -> np.ndarray:
        """Joint torques of the last step, in description order: tau = M_a dv + h_a - J_a' f (actuated rows)."""
        M, nv, nc, x = self.data.M, self.nv, self.nv + self.nf, self.solution
        M[self._tril] = M.T[self._tril]       # _build completes only the rows it needs
        self.tau[:] = M[6:] @ x[:nv] - self.qp.JcT[6:] @ x[nv:nc] + self.data.nle[6:]
        return self.tau[self.v_idx - 6]
