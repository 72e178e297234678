"""The controller's tasks (contacts and costs): each fills its own blocks of the preallocated QP, in place.

A task is built once on views of :class:`~mtmb_ros.control.layout.QPArrays` (its rows of A, lb and ub, its
columns of the contact Jacobian, its rows of the weighted task Jacobians and references) and its ``update(q, v)``
fills them at every control step from the model's data, which the controller has already brought to the
step's state (all terms, at zero joint acceleration, so that the classical accelerations are the drifts
``dJ v``, and frame placements). Task costs are ``1/2 |w (J dv - a)|^2`` with ``a = -kp e - kd de + a_ref -
dJ v``; each task writes ``w J`` and ``w a``. An update hands its views to one compiled function of
:mod:`.kernels`, with its frame's views of the model's data (:class:`Frame`), from which that function
derives the frame's Jacobian and drift (the frame's velocity is ``J v``).
"""

from functools import lru_cache, partial
import math
from typing import Any, Iterable, Optional, Tuple, Union

import numpy as np
from numpy.typing import ArrayLike

from . import kernels
from .config import WbcConfig
from .constraints import friction_pyramid
from .layout import QPArrays


def _kd(kp: float) -> float:
    return 2.0 * math.sqrt(kp)


class Frame:
    """A frame's views of the model's data, and its Jacobian and drift once a kernel has written them.

    The views (the joints' Jacobians, the frame's position and rotation, its parent joint's rotation, velocity
    and acceleration) are references into Pinocchio's data, made once: they follow every update of the data.
    ``views`` is their tuple in :func:`~.kernels.frame_kinematics`' order, with the outputs ``J`` (6 x nv,
    local world-aligned) and ``drift`` (the classical acceleration at zero joint acceleration, ``dJ v``).
    """

    def __init__(self, model: Any, data: Any, frame: int) -> None:
        parent = model.frames[frame].parentJoint
        cols = [k for j in model.supports[parent] if j > 0
                for k in range(model.joints[j].idx_v, model.joints[j].idx_v + model.joints[j].nv)]
        pose = data.oMf[frame]
        self.p, self.R = pose.translation, pose.rotation
        self.J, self.drift = np.zeros((6, model.nv)), np.zeros(6)
        self.views = (data.J, np.array(cols), self.p, data.oMi[parent].rotation,
                      np.array(model.frames[frame].placement.translation), data.v[parent].vector,
                      data.a[parent].vector, self.J, self.drift)

    def update(self) -> None:
        """Write the frame's Jacobian and drift (for the tasks whose kernel does not)."""
        kernels.frame_kinematics(*self.views)


@lru_cache(maxsize=64)
def _contact_frame_cached(n: Tuple[float, ...]) -> np.ndarray:
    nrm = np.array(n)
    t1 = np.cross([0.0, 0.0, 1.0], nrm)
    t1 /= max(np.linalg.norm(t1), 1e-9)
    return np.column_stack([t1, np.cross(nrm, t1), nrm])


def contact_frame(normal: Iterable[float]) -> np.ndarray:
    """Rotation whose columns are (wall tangent, up, normal): hand forces are expressed in it."""
    return _contact_frame_cached(tuple(normal))


def rotation_xyz(rpy: Iterable[float]) -> np.ndarray:
    """Return Rx(roll) Ry(pitch) Rz(yaw), D-Reflex's (Eigen AngleAxis) order for its contact orientations."""
    r, p, y = (float(a) for a in rpy)
    cr, sr, cp, sp, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    Rx = np.array([[1.0, 0.0, 0.0], [0.0, cr, -sr], [0.0, sr, cr]])
    Ry = np.array([[cp, 0.0, sp], [0.0, 1.0, 0.0], [-sp, 0.0, cp]])
    Rz = np.array([[cy, -sy, 0.0], [sy, cy, 0.0], [0.0, 0.0, 1.0]])
    return Rx @ Ry @ Rz


def com_weights(cfg: WbcConfig) -> Tuple[np.ndarray, np.ndarray]:
    """Return the CoM task's axes (those of nonzero weight) and their square-root weights."""
    w = math.sqrt(cfg.com_weight) * np.asarray(cfg.com_axes, dtype=float)
    axes = np.flatnonzero(w)
    return axes, w[axes]


class FootContact:
    """A sole held where it stands: 6 equality rows ``J dv = -kp e - kd J v - dJ v`` (rigid contact).

    Its force is four corner forces in the sole frame, so that the corner wrench map is constant in the local
    frame (``J_local' G``) and so are its rows: a friction pyramid per corner and a normal-force bound per
    corner (which also keeps the centre of pressure inside the sole).
    """

    def __init__(self, pin: Any, model: Any, data: Any, qp: QPArrays, name: str, frame: int, cfg: WbcConfig) -> None:
        self.frame = frame
        self._frame = Frame(model, data, frame)
        r, f = qp.rows[f'feet/{name}'], qp.cols[f'foot_forces/{name}']
        self._A, self._lb, self._ub = qp.A[r, qp.cols['dv']], qp.lb[r], qp.ub[r]
        self._JcT = qp.contact_columns(f)
        xp, xn, yp, yn = cfg.foot_corners
        corners = np.array([[xp, yp, 0.0], [xp, yn, 0.0], [xn, yp, 0.0], [xn, yn, 0.0]])
        G = np.zeros((6, 12))        # corner wrenches in the sole frame: [f; c x f]
        for j, cj in enumerate(corners):
            G[:3, 3 * j:3 * j + 3] = np.eye(3)
            G[3:, 3 * j:3 * j + 3] = [[0.0, -cj[2], cj[1]], [cj[2], 0.0, -cj[0]], [-cj[1], cj[0], 0.0]]
        self._G = G
        self.kp, self._kd = cfg.foot_kp, _kd(cfg.foot_kp)
        self._e, self._a = np.zeros(6), np.zeros(6)
        friction_pyramid(qp, qp.rows[f'foot_friction/{name}'], f, cfg.mu)
        fz = qp.rows[f'foot_fz/{name}']
        for j in range(4):
            qp.A[fz.start + j, f.start + 3 * j + 2] = 1.0
        qp.lb[fz] = cfg.foot_fmin / 4
        qp.ub[fz] = cfg.foot_fmax / 4

    def set_reference(self, pose: Any) -> None:
        """Hold the sole at ``pose`` (SE3), cached as plain arrays (an SE3 attribute read costs about 0.5 us)."""
        self.ref = pose
        self._p = pose.translation.copy()
        self._R = pose.rotation.copy()

    def update(self, q: np.ndarray, v: np.ndarray) -> None:
        fr = self._frame
        kernels.foot_rows(*fr.views[:3], fr.R, *fr.views[3:], self._G, self._JcT, self._p, self._R, v, self.kp,
                          self._kd, self._e, self._A, self._lb, self._ub)


class Hand:
    """A hand: a position task while free; once it touches, a unilateral contact held at a point.

    The contact's motion is a high-weight cost, not an equality: with both feet rigid, a rigid hand closes a
    kinematic loop that joint and torque limits can make infeasible. Its force (in the wall's contact frame:
    tangent, up, normal toward the robot) is zero while the hand is free, and in contact lies in a friction
    pyramid with a bounded normal push, regularised toward ``hand_push``.

    With ``hand_contact_type: rigid`` a contact is D-Reflex's TSID Contact6d instead: 6 equality rows hold the
    hand's pose (the contact reference and the orientation at the switch), its force is four corner forces of a
    square patch in the wall's plane (a pyramid and a normal bound, ``hand_fmin / 4``, per corner), and its task
    rows are zeroed. Free, its motion rows are unbounded and its forces zero.

    With ``hand_orientation_weight`` > 0 the hand's orientation has rows too (D-Reflex's SE3 hand tasks): held
    at the start pose's while free (D-Reflex's hand targets shift the position only), and at the orientation
    of the switch to contact with the contact's weight and gain (its 6-D contact, reset to the touching pose).
    """

    def __init__(self, pin: Any, model: Any, data: Any, qp: QPArrays, name: str, frame: int, cfg: WbcConfig) -> None:
        self.frame = frame
        self._frame = Frame(model, data, frame)
        self._zero3 = np.zeros(3)
        f, tr = qp.cols[f'hand_forces/{name}'], qp.task_rows[f'hands/{name}']
        self._JcT = qp.contact_columns(f)
        self._J, self._r = qp.task_J[tr], qp.task_r[tr]
        self.rigid = cfg.hand_contact_type == 'rigid'
        self.oriented = qp.task_rows.count('hand_rot') > 0
        if self.oriented:
            rr = qp.task_rows[f'hand_rot/{name}']
            self._J_rot, self._r_rot = qp.task_J[rr], qp.task_r[rr]
            self._w_rot = math.sqrt(cfg.hand_orientation_weight)
        self.kp, self._kd, self._w = cfg.hand_kp, _kd(cfg.hand_kp), math.sqrt(cfg.hand_weight)
        self.contact_kp, self._contact_kd = cfg.hand_contact_kp, _kd(cfg.hand_contact_kp)
        self._w_contact = math.sqrt(cfg.hand_contact_weight)
        friction_pyramid(qp, qp.rows[f'hand_friction/{name}'], f, cfg.hand_mu)
        box = qp.rows[f'hand_force/{name}']
        self._lb_f, self._ub_f, self._g = qp.lb[box], qp.ub[box], qp.g[f]
        self._fmin: Union[np.ndarray, Tuple[float, float, float]]     # per corner (rigid) or per axis (point)
        self._fmax: Union[np.ndarray, Tuple[float, float, float]]
        if self.rigid:
            # One normal bound per corner; the tangents follow (a pyramid with a zero normal is a zero force).
            for j in range(4):
                qp.A[box.start + j, f.start + 3 * j + 2] = 1.0
            self._fmin, self._fmax = np.full(4, cfg.hand_fmin / 4), np.full(4, cfg.hand_fmax / 4)
            self._push_g = -cfg.force_reg * np.tile([0.0, 0.0, cfg.hand_push / 4], 4)
            cr = qp.rows[f'hand_contact/{name}']
            self._Ac, self._lbc, self._ubc = qp.A[cr, qp.cols['dv']], qp.lb[cr], qp.ub[cr]
            h = cfg.hand_patch / 2
            self._corners = np.array([[h, h, 0.0], [h, -h, 0.0], [-h, h, 0.0], [-h, -h, 0.0]])
            self._G = np.zeros((6, 12))     # corner forces (wall frame) -> wrench at the hand frame (world axes)
            self._e6 = np.zeros(6)
        else:
            qp.A[box, f] = np.eye(3)
            self._fmin, self._fmax = (-np.inf, -np.inf, cfg.hand_fmin), (np.inf, np.inf, cfg.hand_fmax)
            self._push_g = -cfg.force_reg * np.array([0.0, 0.0, cfg.hand_push])
        self._rows_set: Optional[bool] = None    # contact state the force rows were last set for
        self.reset(np.zeros(3))

    def reset(self, pos: np.ndarray, rot: Optional[np.ndarray] = None) -> None:
        """Free, tracking ``pos`` at rest (and the orientation ``rot``, a world rotation, when oriented)."""
        self.ref, self.vref, self.aref = pos.copy(), np.zeros(3), np.zeros(3)
        self.contact = False
        self.contact_ref = np.zeros(3)
        rot = np.eye(3) if rot is None else rot
        self.set_orientation(rot, rot)
        self.set_normal(np.array([0.0, 1.0, 0.0]))

    def set_orientation(self, rot_ref: ArrayLike, contact_rot_ref: ArrayLike) -> None:
        """Set the orientation held while free and the one held in contact (world rotations)."""
        self.rot_ref, self.contact_rot_ref = np.array(rot_ref, dtype=float), np.array(contact_rot_ref, dtype=float)

    def set_normal(self, normal: np.ndarray) -> None:
        """Set the contact normal (unit, toward the robot) and the contact frame built on it."""
        self.normal = normal
        self._R = contact_frame(normal)
        if self.rigid:
            R, G = self._R, self._G
            for j, c in enumerate(self._corners @ R.T):    # the patch lies in the wall's plane
                G[:3, 3 * j:3 * j + 3] = R
                G[3:, 3 * j:3 * j + 3] = np.array([[0.0, -c[2], c[1]], [c[2], 0.0, -c[0]], [-c[1], c[0], 0.0]]) @ R

    def update(self, q: np.ndarray, v: np.ndarray) -> None:
        fr = self._frame
        if self.rigid:
            fr.update()
            self._update_rigid(fr.J, fr.p, fr.R, v, fr.drift)
        else:
            if self.contact:
                kernels.point_hand_rows(*fr.views, self._R, self._JcT, self.contact_ref, v, self._zero3,
                                        self._zero3, self.contact_kp, self._contact_kd, self._w_contact, self._J,
                                        self._r)
            else:
                kernels.point_hand_rows(*fr.views, self._R, self._JcT, self.ref, v, self.vref, self.aref, self.kp,
                                        self._kd, self._w, self._J, self._r)
            if self.oriented:
                self._update_orientation(fr.J, fr.R, v, fr.drift)
        if self.contact != self._rows_set:       # the force bounds change with the contact only
            self._set_force_rows()

    def _update_orientation(self, J6: np.ndarray, R: np.ndarray, v: np.ndarray, drift: np.ndarray) -> None:
        # World-frame rotation error, as the torso task's: the start pose's while free, the switch's in contact.
        if self.contact:
            kernels.orientation_task(J6, self.contact_rot_ref, R, v, drift, self.contact_kp, self._contact_kd,
                                     self._w_contact, self._J_rot, self._r_rot)
        else:
            kernels.orientation_task(J6, self.rot_ref, R, v, drift, self.kp, self._kd, self._w_rot, self._J_rot,
                                     self._r_rot)

    def _update_rigid(self, J6: np.ndarray, p: np.ndarray, R: np.ndarray, v: np.ndarray, drift: np.ndarray) -> None:
        """Rigid contact: its 6 motion rows are equalities toward the contact pose; free: a free hand's tasks."""
        np.matmul(J6.T, self._G, out=self._JcT)
        if not self.contact:               # its motion rows were freed at the switch (_set_force_rows)
            kernels.position_task(J6, p, self.ref, v, self.vref, self.aref, drift, self.kp, self._kd, self._w,
                                  self._J, self._r)
            if self.oriented:
                self._update_orientation(J6, R, v, drift)
        else:
            kernels.rigid_rows(J6, p, R, self.contact_ref, self.contact_rot_ref, v, drift, self.contact_kp,
                               self._contact_kd, self._e6, self._Ac, self._lbc, self._ubc)
            self._J[:] = 0.0              # the contact's rows hold the hand (D-Reflex zeroes its SE3 task's gains)
            self._r[:] = 0.0
            if self.oriented:
                self._J_rot[:] = 0.0
                self._r_rot[:] = 0.0

    def _set_force_rows(self) -> None:
        if self.contact:
            self._lb_f[:] = self._fmin
            self._ub_f[:] = self._fmax
            self._g[:] = self._push_g
        else:
            self._lb_f[:] = self._ub_f[:] = 0.0
            self._g[:] = 0.0
            if self.rigid:                 # no motion rows while free (contact steps rewrite all three)
                self._Ac[:] = 0.0
                self._lbc[:], self._ubc[:] = -np.inf, np.inf
        self._rows_set = self.contact


class ComTask:
    """The centre of mass held at its reference on the weighted axes (xy by default)."""

    def __init__(self, pin: Any, model: Any, data: Any, qp: QPArrays, cfg: WbcConfig) -> None:
        # Its velocity and drift from computeAllTerms' zero-acceleration pass (no second kinematics pass).
        self._com = partial(pin.centerOfMass, model, data, pin.KinematicLevel.ACCELERATION, False)
        self._views = (data.com[0], data.vcom[0], data.acom[0])     # views into the data: they follow it
        self._Jcom = data.Jcom
        self.axes, self._w = com_weights(cfg)
        tr = qp.task_rows['com']
        self._J, self._r = qp.task_J[tr], qp.task_r[tr]
        self.kp, self._kd = cfg.com_kp, _kd(cfg.com_kp)
        self.ref = np.zeros(3)

    def update(self, q: np.ndarray, v: np.ndarray) -> None:
        self._com()
        kernels.com_task(*self._views, self.ref, self._Jcom, self.axes, self._w, self.kp, self._kd, self._J, self._r)


class TorsoTask:
    """The torso's orientation held at its reference."""

    def __init__(self, pin: Any, model: Any, data: Any, qp: QPArrays, frame: int, cfg: WbcConfig) -> None:
        self.frame = frame
        self._frame = Frame(model, data, frame)
        tr = qp.task_rows['torso']
        self._J, self._r = qp.task_J[tr], qp.task_r[tr]
        self.kp, self._kd, self._w = cfg.torso_kp, _kd(cfg.torso_kp), math.sqrt(cfg.torso_weight)
        self.set_reference(np.eye(3))

    def set_reference(self, R: np.ndarray) -> None:
        """Hold the torso at rotation ``R`` (world)."""
        self.ref = R

    def update(self, q: np.ndarray, v: np.ndarray) -> None:
        if not self._w:
            return          # weight 0 (D-Reflex's): the layout gives it no rows
        fr = self._frame
        fr.update()
        kernels.orientation_task(fr.J, self.ref, fr.R, v, fr.drift, self.kp, self._kd, self._w, self._J, self._r)


class MomentumTask:
    """Angular momentum about the CoM damped toward zero (TSID TaskMEquality: dL = -kp L), x and y only.

    It reads the model's data: the centroidal map ``Ag`` of the step's ``computeAllTerms``, and the momentum
    ``h = Ag v`` and its drift ``dAg v``, which the controller derives from that pass's accelerations with
    ``computeCentroidalMomentumTimeVariation(model, data)`` when this task is on.
    """

    def __init__(self, data: Any, qp: QPArrays, cfg: WbcConfig) -> None:
        self._views = (data.Ag, data.hg.vector, data.dhg.vector)      # views into the data: they follow it
        tr = qp.task_rows['momentum']
        self._J, self._r = qp.task_J[tr], qp.task_r[tr]
        self.kp, self._w = cfg.momentum_kp, math.sqrt(cfg.momentum_weight)

    def update(self, q: np.ndarray, v: np.ndarray) -> None:
        kernels.momentum_task(*self._views, self.kp, self._w, self._J, self._r)


class PostureTask:
    """Joints toward the reference posture: the diagonal of P (constant, ``weights``) and the gradient g."""

    def __init__(self, qp: QPArrays, weights: np.ndarray, cfg: WbcConfig) -> None:
        self.weights = weights
        self._g = qp.g[qp.cols['dv']][6:]
        self.kp, self._kd = cfg.posture_kp, _kd(cfg.posture_kp)
        self.ref = np.zeros(len(weights))

    def update(self, q: np.ndarray, v: np.ndarray) -> None:
        kernels.posture_gradient(q, v, self.ref, self.weights, self.kp, self._kd, self._g)
