"""The simulated Talos: MuJoCo stepping, faults, contacts and stop rules (its state: ``sim/state.py``).

Contact events (classified after every control period; which of them stop an episode is the scenario's
``stop_rules``, see ``scenario/stop_rules.py``; D-Reflex's ``damage_run.cpp`` has the first two):
- ``fall``: the floor touches any body but a foot (``leg_*_6_link``). An amputation stump is not a foot, so a
  stump on the floor is a fall (the robot may not stand on it). Also a fall: the head or base height of the
  simulated robot differs from the controller's model by more than ``height_gap`` (0.4 m).
- ``forbidden_wall_contact``: the wall touches any body but the grippers (``gripper_*``) and arms (``arm_*``,
  ``wrist_*``); before the fault any wall contact at all rejects the situation.
- ``self_collision``: two robot bodies touch (pairs disabled in the SRDF are excluded, as are parent-child).
  With ``self_contacts`` they collide and push each other. Without (D-Reflex's DART, whose links pass through
  each other) a simulator made with ``detect_self`` still sees them: after each control period it runs MuJoCo's
  collision detection on a copy of the pose in the self-contact model, which exerts no force.
- a gripper touching the wall is the "good contact" of that hand: its first one fixes the reached position.
Contacts are classified with a lookup table over geom pairs, in one compiled pass over the contacts.
"""

import copy
from dataclasses import replace
from typing import Any, Dict, List, Optional, Tuple, TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike

from mtmb_ros import statuses as result
from mtmb_ros.robot import faults as faults_mod
from mtmb_ros.robot.model import build_mj_spec, FOOT_BODIES, HAND_FRAMES, HEAD_BODY, load_description
from mtmb_ros.sim.config import SimConfig, SOFT_FRICTION
from mtmb_ros.sim.scene import add_floor_and_wall, place_wall, Wall
# (The robot state and its conversions are importable from here too.)
from mtmb_ros.sim.state import half_sitting_state, measured_pin_state, pin_to_robot_state, RobotState  # noqa: F401
from mtmb_ros.sim.step_checks import (all_finite, contact_bits, FLOOR_BITS, REACH_ARM, ROBOT_BITS, skip_far_wall_pairs,
                                      WALL_BITS)

if TYPE_CHECKING:
    from mtmb_ros.control.wbc import WholeBodyController

# Geom classes.
OTHER, FLOOR, WALL, FOOT, GRIPPER_R, GRIPPER_L, ARM, BODY = range(8)
# Pair events, by priority (the largest code of a step wins).
OK, GOOD_RIGHT, GOOD_LEFT, SELF, WALL_BAD, FALL = 0, 1, 2, 3, 4, 5
EVENT_STATUS = {SELF: result.SELF_COLLISION, WALL_BAD: result.FORBIDDEN_WALL_CONTACT, FALL: result.FALL}


def _pair_table() -> np.ndarray:
    t = np.zeros((8, 8), dtype=np.int8)
    robot = (FOOT, GRIPPER_R, GRIPPER_L, ARM, BODY)
    for a in robot:
        for b in robot:
            t[a, b] = SELF
        t[FLOOR, a] = t[a, FLOOR] = FALL
        t[WALL, a] = t[a, WALL] = WALL_BAD
    t[FLOOR, FOOT] = t[FOOT, FLOOR] = OK
    t[WALL, ARM] = t[ARM, WALL] = OK
    t[WALL, GRIPPER_R] = t[GRIPPER_R, WALL] = GOOD_RIGHT
    t[WALL, GRIPPER_L] = t[GRIPPER_L, WALL] = GOOD_LEFT
    return t


PAIR_TABLE = _pair_table()


_MODEL_CACHE: Dict[Tuple[Any, ...], Any] = {}


def compiled_model(cfg: SimConfig, fault_set: Optional[faults_mod.FaultSet] = None) -> Any:
    """Return the compiled MuJoCo model for a fault configuration (compiled once per process, then cached)."""
    import mujoco
    fault_set = fault_set or faults_mod.FaultSet()
    key = (cfg.key(), fault_set)
    if key not in _MODEL_CACHE:
        desc = load_description()
        spec = build_mj_spec(desc, actuation=cfg.actuation, kp=cfg.kp, kv=cfg.kv, joint_damping=cfg.joint_damping)
        add_floor_and_wall(spec, friction=cfg.friction, solref=cfg.solref)
        if not cfg.self_contacts:
            # Robot geoms collide with the scene only: (contype & conaffinity) is 0 between two robot geoms.
            for g in spec.geoms:
                g.contype, g.conaffinity = {'floor': FLOOR_BITS, 'wall': WALL_BITS}.get(g.name, ROBOT_BITS)
        faults_mod.apply_to_spec(spec, fault_set, lock_solref=cfg.lock_solref)
        spec.option.timestep = cfg.timestep
        spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
        # With friction_from 'touch' the model starts with MuJoCo's friction; Simulator.harden_friction switches.
        set_friction(spec.option, SOFT_FRICTION if cfg.switches_friction else cfg.hard_friction)
        _MODEL_CACHE[key] = spec.compile()
    return _MODEL_CACHE[key]


def set_friction(option: Any, settings: Tuple[int, str, float]) -> None:
    """Set MuJoCo's friction solver options (an ``mjOption`` or a spec's) to (noslip_iterations, cone, impratio)."""
    import mujoco
    option.noslip_iterations, cone, option.impratio = settings
    option.cone = getattr(mujoco.mjtCone, f'mjCONE_{cone.upper()}')


def detection_model(cfg: SimConfig, fault_set: Optional[faults_mod.FaultSet] = None) -> Any:
    """Return the model that detects robot-robot contacts for ``cfg`` without physical self-contacts.

    The self-contact model of the same fault set (so the same joints, bodies and SRDF excludes), with the floor
    and wall left out: only the robot's own pairs are detected, exactly those the physical model would collide.
    """
    fault_set = fault_set or faults_mod.FaultSet()
    key = ('detect', cfg.key(), fault_set)
    if key not in _MODEL_CACHE:
        m = copy.copy(compiled_model(replace(cfg, self_contacts=True), fault_set))
        for name in ('floor', 'wall'):
            g = m.geom(name).id
            m.geom_contype[g] = m.geom_conaffinity[g] = 0
        _MODEL_CACHE[key] = m
    return _MODEL_CACHE[key]


class Simulator:
    """One MuJoCo Talos, optionally damaged; reused across episodes with :meth:`load`."""

    def __init__(self, cfg: Optional[SimConfig] = None, fault_set: Optional[faults_mod.FaultSet] = None,
                 detect_self: bool = False) -> None:
        import mujoco
        self._mj = mujoco
        self.cfg = cfg or SimConfig()
        self.cfg.validate()
        self.desc = load_description()
        self.faults = fault_set or faults_mod.FaultSet()
        self.model = compiled_model(self.cfg, self.faults)
        self.data = mujoco.MjData(self.model)
        # Robot-robot contacts without their forces (see the module docstring); None: not looked for.
        self._detect: Optional[Tuple[Any, Any]] = None
        if detect_self and not self.cfg.self_contacts:
            dm = detection_model(self.cfg, self.faults)
            self._detect = (dm, mujoco.MjData(dm))
        m = self.model
        names = self.desc.joint_names
        jid = [m.joint(n).id if self._has('joint', n) else -1 for n in names]
        self.present = np.array([j >= 0 for j in jid])
        self._qadr = np.array([m.jnt_qposadr[j] for j in jid if j >= 0])
        self._vadr = np.array([m.jnt_dofadr[j] for j in jid if j >= 0])
        self._act = np.array([m.actuator(n).id for n, ok in zip(names, self.present) if ok])
        self.locked = self.faults.of_kind(faults_mod.LOCKED)
        self._lock_eq = [m.equality(f'lock_{j}').id for j in self.locked]
        self._lock_idx = [names.index(j) for j in self.locked]
        self._geom_class = self._classify_geoms()
        cls = self._geom_class
        self._pair_bits = (1 << PAIR_TABLE[cls[:, None], cls[None, :]]).astype(np.int64)   # geom x geom
        self._all_present = bool(self.present.all())
        # The robot geoms whose wall pairs step() switches off while they are far from the wall (default model).
        # (Every geom but the floor and the wall: the bits themselves may be switched off by another simulator of
        # the same cached model.)
        scene = (m.geom('floor').id, m.geom('wall').id)
        self._robot_geoms = (np.array([g for g in range(m.ngeom) if g not in scene], dtype=np.int64)
                             if not self.cfg.self_contacts else np.zeros(0, dtype=np.int64))
        self._wall_geom = w = m.geom('wall').id
        self._filter_wall = not self.cfg.self_contacts and len(self._robot_geoms) > 0
        # Views of the arrays the per-step checks read (MuJoCo's arrays stay where they are for a model's life).
        d = self.data
        self._wall_args = (d.geom_xpos, m.geom_rbound, self._robot_geoms, d.geom_xpos[w], d.geom_xmat[w],
                           m.geom_size[w], d.qvel, float(m.opt.timestep), REACH_ARM, m.geom_contype,
                           m.geom_conaffinity)
        self._qpos, self._qvel = d.qpos, d.qvel
        self._substeps = self.cfg.substeps
        self._hand_body = {h: m.body(b).id for h, b in HAND_FRAMES.items()}
        self._head = m.body(HEAD_BODY).id
        self._base = m.body('base_link').id
        self.wall: Optional[Wall] = None

    def _has(self, kind: str, name: str) -> bool:
        try:
            getattr(self.model, kind)(name)
            return True
        except KeyError:
            return False

    def _classify_geoms(self) -> np.ndarray:
        m = self.model
        cls = np.full(m.ngeom, BODY, dtype=np.int8)
        for g in range(m.ngeom):
            name = m.geom(g).name
            body = m.body(m.geom_bodyid[g]).name
            if name == 'floor':
                cls[g] = FLOOR
            elif name == 'wall':
                cls[g] = WALL
            elif body in FOOT_BODIES:
                cls[g] = FOOT
            elif body.startswith('gripper_right'):
                cls[g] = GRIPPER_R
            elif body.startswith('gripper_left'):
                cls[g] = GRIPPER_L
            elif body.startswith(('arm_', 'wrist_')):
                cls[g] = ARM
            elif m.body_mocapid[m.geom_bodyid[g]] >= 0 or m.geom_bodyid[g] == 0:
                cls[g] = OTHER
        return cls

    # ----------------------------------------------------------------------------------------------------
    def set_wall(self, wall: Wall) -> None:
        self.wall = wall
        place_wall(self.model, self.data, wall)

    def load(self, state: RobotState, ctrl: Optional[ArrayLike] = None) -> None:
        """Reset the simulation to ``state`` (joints missing from this model are skipped)."""
        mj, d = self._mj, self.data
        if self.cfg.switches_friction:
            set_friction(self.model.opt, SOFT_FRICTION)     # the model is shared: every episode starts soft
        mj.mj_resetData(self.model, d)
        if self.wall is not None:
            place_wall(self.model, d, self.wall)   # mj_resetData put the mocap wall back
        d.time = state.time
        d.qpos[:7] = state.base_qpos
        d.qvel[:6] = state.base_qvel
        d.qpos[self._qadr] = state.q[self.present]
        d.qvel[self._vadr] = state.v[self.present]
        for eq, i in zip(self._lock_eq, self._lock_idx):
            self.model.eq_data[eq, 0] = state.q[i]
        self.set_targets(state.q if ctrl is None else ctrl)
        if len(self._robot_geoms):      # every wall pair on: this pose's contacts in full
            self.model.geom_contype[self._robot_geoms] = ROBOT_BITS[0]
            self.model.geom_conaffinity[self._robot_geoms] = ROBOT_BITS[1]
        mj.mj_forward(self.model, d)
        if self._detect is not None:
            self._detect[1].qpos[:] = d.qpos        # d.contact is of this pose until the next step

    def state(self) -> RobotState:
        """Return the current :class:`RobotState` (NaN for joints this model does not have)."""
        d = self.data
        q = np.full(self.desc.n_joints, np.nan)
        v = np.full(self.desc.n_joints, np.nan)
        q[self.present] = d.qpos[self._qadr]
        v[self.present] = d.qvel[self._vadr]
        return RobotState(float(d.time), d.qpos[:7].copy(), d.qvel[:6].copy(), q, v)

    def harden_friction(self) -> None:
        """Apply the configured friction settings from the next step on (``friction_from: touch``; else a no-op)."""
        if self.cfg.switches_friction:
            set_friction(self.model.opt, self.cfg.hard_friction)

    def set_targets(self, u: ArrayLike) -> None:
        """Position targets (position mode) or torques (torque mode), description order."""
        self.data.ctrl[:] = u if self._all_present else np.asarray(u)[self.present]

    def step(self) -> None:
        """Advance one control period."""
        mj, m, d = self._mj, self.model, self.data
        for k in range(self._substeps):
            if self._filter_wall:
                self._skip_far_wall_pairs()
            if k == self._substeps - 1 and self._detect is not None:
                # The contacts of d.contact are those of the pose before the last step: detect on that one.
                self._detect[1].qpos[:] = d.qpos
            mj.mj_step(m, d)

    def _skip_far_wall_pairs(self) -> None:
        """Robot-wall pairs that cannot touch at the next step are left out of its collision pass (exact).

        Testing a mesh against the wall's box costs MuJoCo about 20 us a step whether they touch or not; a
        bounding-sphere bound (``step_checks.skip_far_wall_pairs``) rules most of them out in under a microsecond.
        """
        skip_far_wall_pairs(*self._wall_args)

    @property
    def sees_self_contacts(self) -> bool:
        """Say whether robot-robot contacts are seen: physical ones, or detected ones (``detect_self``)."""
        return self.cfg.self_contacts or self._detect is not None

    def detected_self_contacts(self) -> int:
        """Run the detection pass (``detect_self``) on the pose of ``data.contact``; return its contact count."""
        assert self._detect is not None, 'a simulator made without detect_self has no detection pass'
        dm, dd = self._detect
        self._mj.mj_kinematics(dm, dd)
        self._mj.mj_collision(dm, dd)
        return dd.ncon

    def contact_event(self) -> Tuple[int, bool, bool]:
        """Worst pair event of the current contacts, and which grippers touch the wall: (code, right, left)."""
        d = self.data
        code = OK
        if self._detect is not None and self.detected_self_contacts():
            code = SELF                     # the detection model has robot-robot pairs only
        if d.ncon == 0:
            return code, False, False
        bits = contact_bits(d.contact.geom, self._pair_bits)
        return (max(code, bits.bit_length() - 1), bool(bits & (1 << GOOD_RIGHT)),
                bool(bits & (1 << GOOD_LEFT)))

    def contact_names(self, code: int) -> List[Tuple[str, str]]:
        """Body pairs of the current contacts with event ``code`` (for the episode's event details)."""
        m, d = self.model, self.data
        if code == SELF and self._detect is not None:
            m, d = self._detect[0], self._detect[1]
        out = []
        for k in range(d.ncon):
            g1, g2 = d.contact.geom1[k], d.contact.geom2[k]
            if PAIR_TABLE[self._geom_class[g1], self._geom_class[g2]] == code:
                out.append((m.body(m.geom_bodyid[g1]).name, m.body(m.geom_bodyid[g2]).name))
        return out

    def hand_position(self, hand: str) -> np.ndarray:
        return self.data.xpos[self._hand_body[hand]].copy()

    @property
    def head_height(self) -> float:
        return float(self.data.xpos[self._head][2])

    @property
    def base_height(self) -> float:
        return float(self.data.xpos[self._base][2])

    def finite(self) -> bool:
        return bool(all_finite(self._qpos, self._qvel))


def height_mismatch(sim: Simulator, ctl: 'WholeBodyController') -> float:
    """Largest gap between the simulated and the model head / base heights (m)."""
    return max(abs(sim.head_height - ctl.head_height), abs(sim.base_height - ctl.base_height))
