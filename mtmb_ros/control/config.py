"""The whole-body controller's parameters: task weights and gains, contact and limit settings, the QP backend."""

from dataclasses import dataclass, field, fields
import math
from typing import Any, Dict, Mapping, Optional, Sequence, Tuple

from mtmb_ros.params import from_mapping


@dataclass
class WbcConfig:
    """Weights and gains (D-Reflex's starting values unless said otherwise; kd = 2 sqrt(kp))."""

    dt: float = 0.002
    open_loop: bool = True
    backend: str = 'osqp'
    qp_settings: Dict[str, Any] = field(default_factory=dict)
    qp_scaling: str = 'cold_start'             # OSQP's equilibration: cold_start (ours) or every_step (its own)
    qp_iteration_cap: int = 200                # OSQP: stop there if nearly feasible (qp.py); 0: up to max_iter
    qp_warm_start: str = 'extrapolate'         # OSQP: a warm step starts from the last two steps' line (qp.py)
    com_weight: float = 1000.0
    com_kp: float = 30.0
    com_axes: Tuple[float, float, float] = (1.0, 1.0, 0.0)     # xy only
    torso_weight: float = 0.0
    torso_kp: float = 30.0
    momentum_weight: float = 1000.0            # angular momentum (x, y) damping task (D-Reflex)
    momentum_kp: float = 30.0
    hand_weight: float = 1000.0
    hand_kp: float = 30.0
    hand_orientation_weight: float = 0.0       # > 0: the hands' orientation rows too (D-Reflex's SE3 tasks: 1000)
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
    # What a hand contact is: 'point' (one force in a friction pyramid, its motion a high-weight cost) or 'rigid'
    # (D-Reflex's TSID Contact6d: the hand's 6-D motion held by equality rows, four corner forces of a square
    # patch hand_patch wide, hand_fmin shared by the corners).
    hand_contact_type: str = 'point'
    hand_patch: float = 0.08
    # With hand_contact 'reflex': the world orientation (roll, pitch, yaw; R = Rx Ry Rz) a reflex contact holds
    # from the reflex to the first touch, for the right hand (the left hand holds its mirror image in y).
    # D-Reflex: (-1.57, 0, 0). None: the hand's orientation at the switch. Acts on rigid or oriented hands.
    hand_reflex_rpy: Optional[Sequence[float]] = None
    mu: float = 0.3
    foot_fmin: float = 5.0
    foot_fmax: float = 1500.0
    foot_corners: Tuple[float, float, float, float] = (0.1, -0.11, 0.069, -0.069)  # x+ x- y+ y- (0.21 x 0.138 m sole)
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
    torque_limits: Optional[bool] = None

    @classmethod
    def from_dict(cls, d: Optional[Mapping[str, Any]]) -> 'WbcConfig':
        """Build from a mapping (a config section); unknown keys and bad values raise ``ValueError``."""
        cfg: WbcConfig = from_mapping(cls, d, 'controller')
        return cfg

    def validate(self) -> None:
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
                  'hand_orientation_weight',
                  'force_reg', 'com_kp', 'torso_kp', 'hand_kp', 'posture_kp', 'foot_kp', 'hand_contact_kp',
                  'hand_contact_weight', 'mu',
                  'hand_mu'):
            if getattr(self, k) < 0:
                raise ValueError(f'controller parameter {k} must be >= 0, got {getattr(self, k)}')
        if self.qp_scaling not in ('cold_start', 'every_step'):
            raise ValueError("controller parameter qp_scaling must be 'cold_start' or 'every_step', got "
                             f'{self.qp_scaling!r}')
        if self.qp_warm_start not in ('extrapolate', 'previous'):
            raise ValueError("controller parameter qp_warm_start must be 'extrapolate' or 'previous', got "
                             f'{self.qp_warm_start!r}')
        cap = self.qp_iteration_cap
        if isinstance(cap, bool) or not isinstance(cap, int) or cap < 0:
            raise ValueError(f'controller parameter qp_iteration_cap must be an integer >= 0, got {cap!r}')
        if self.hand_contact_type not in ('point', 'rigid'):
            raise ValueError("controller parameter hand_contact_type must be 'point' or 'rigid', got "
                             f'{self.hand_contact_type!r}')
        if self.hand_reflex_rpy is not None:
            rpy = self.hand_reflex_rpy
            if (not isinstance(rpy, (list, tuple)) or len(rpy) != 3
                    or not all(isinstance(a, (int, float)) and not isinstance(a, bool) and math.isfinite(a)
                               for a in rpy)):
                raise ValueError(f'controller parameter hand_reflex_rpy must be null or 3 finite angles (rad), '
                                 f'got {rpy!r}')
            if self.hand_contact != 'reflex':
                raise ValueError("controller parameter hand_reflex_rpy needs hand_contact: reflex (it is the "
                                 "reflex contact's orientation)")
            if self.hand_contact_type != 'rigid' and self.hand_orientation_weight <= 0:
                raise ValueError('controller parameter hand_reflex_rpy acts on rigid or oriented hands only: set '
                                 'hand_contact_type: rigid or hand_orientation_weight > 0')
        if not 0 < self.hand_patch <= 0.3:
            raise ValueError(f'controller parameter hand_patch must be in (0, 0.3] m, got {self.hand_patch}')
        if self.torque_limits not in (None, True, False):
            raise ValueError(f'controller parameter torque_limits must be true, false or null, got '
                             f'{self.torque_limits!r}')
        if not 0 <= self.foot_fmin < self.foot_fmax or not 0 <= self.hand_fmin < self.hand_fmax:
            raise ValueError('force bounds must satisfy 0 <= fmin < fmax')
        check_qp_settings(self.backend, self.qp_settings)


PROXQP_SETTINGS = ('eps_abs', 'max_iter')     # what ProxqpSolver reads


def check_qp_settings(backend: str, settings: Any) -> None:
    """Raise ``ValueError`` on ``qp_settings`` that ``backend`` would refuse, before any episode runs.

    OSQP's own check decides (the settings are tried on a one-variable problem); ProxQP takes two settings.
    """
    if not isinstance(settings, Mapping):
        raise ValueError(f'controller parameter qp_settings must be a mapping, got {settings!r}')
    for k, v in settings.items():
        if isinstance(v, float) and not math.isfinite(v):
            raise ValueError(f'controller parameter qp_settings.{k} must be finite, got {v}')
    if backend == 'proxqp':
        unknown = sorted(set(settings) - set(PROXQP_SETTINGS))
        if unknown:
            raise ValueError(f'controller parameter qp_settings: ProxQP takes {list(PROXQP_SETTINGS)}, got {unknown}')
        eps, it = settings.get('eps_abs', 1e-5), settings.get('max_iter', 1000)
        if (isinstance(eps, bool) or not isinstance(eps, (int, float)) or eps <= 0
                or isinstance(it, bool) or not isinstance(it, int) or it < 1):
            raise ValueError(f'controller parameter qp_settings: ProxQP needs eps_abs > 0 and an integer max_iter '
                             f'>= 1, got {dict(settings)}')
    elif backend == 'osqp':
        import numpy as np
        import osqp
        from osqp.interface import OSQPException
        import scipy.sparse as sp
        one = sp.csc_matrix(np.eye(1))
        try:
            osqp.OSQP().setup(one, np.zeros(1), one, -np.ones(1), np.ones(1), **dict({'verbose': False}, **settings))
        except (OSQPException, TypeError, ValueError) as e:
            raise ValueError(f'controller parameter qp_settings {dict(settings)}: OSQP refuses them ({e!r})') from None
