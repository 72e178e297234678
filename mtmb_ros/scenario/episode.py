"""Episodes: evaluate a command (target contact position(s) on the wall) on a task, in-process.

``Evaluator.evaluate(situation, hands, command)`` restarts the situation at its fault-time snapshot on the
damaged robot, gives the controller the wall target(s) one control period after the fault (as D-Reflex, at
4.002 s), and runs until a stop rule fires or ``max_time`` (f_max = 10 s) is reached. It returns an
:class:`EpisodeResult`: fitness (time of the stop event), the *reached* contact position of each hand (wall
coordinates of the gripper frame at its first wall contact), the behaviour cell(s) and a status. The same
inputs give the same result, bit for bit: the QP solver starts cold at every episode.
"""

from dataclasses import dataclass, field
import math
import time

import numpy as np

from mtmb_ros.config import Config, load_config
from mtmb_ros.control.wbc import WholeBodyController
from mtmb_ros.robot.model import load_description, start_pin
from mtmb_ros.scenario import stop_rules
from mtmb_ros.scenario.situation import Snapshot
from mtmb_ros.sim import simulator as simmod
from mtmb_ros.sim.simulator import Simulator

TIMEOUT = 'timeout'
FALL = 'fall'
SELF_COLLISION = 'self_collision'
FORBIDDEN_WALL_CONTACT = 'forbidden_wall_contact'
CONTROLLER_FAILURE = 'controller_failure'
INVALID_COMMAND = 'invalid_command'
STATUSES = (TIMEOUT, FALL, SELF_COLLISION, FORBIDDEN_WALL_CONTACT, CONTROLLER_FAILURE, INVALID_COMMAND)
HANDS_OF_TASK = {'right': ('right',), 'both': ('right', 'left')}


@dataclass
class EpisodeResult:
    """What one evaluation returns."""

    situation_id: int
    hands: str
    command: tuple
    fitness: float
    status: str
    reached: dict = field(default_factory=dict)     # hand -> (X, Z) wall coordinates of the first contact
    cells: tuple = None                             # (i, j) per hand of the task, or None (no behaviour)
    events: list = field(default_factory=list)
    wall_time: float = 0.0
    outcomes: dict = None       # rule set -> outcome (fitness, status, reached, cells, event); all_rules only

    def to_dict(self):
        d = {'situation_id': self.situation_id, 'hands': self.hands, 'command': list(self.command),
             'fitness': self.fitness, 'status': self.status,
             'reached': {h: list(p) for h, p in self.reached.items()},
             'cells': None if self.cells is None else list(self.cells), 'events': list(self.events),
             'wall_time': self.wall_time}
        if self.outcomes is not None:
            d['outcomes'] = self.outcomes
        return d


def min_jerk(p0, p1, T, t):
    """Position, velocity and acceleration of a minimum-jerk path from p0 to p1 in T s, at time t."""
    if T <= 0 or t >= T:
        return p1.copy(), np.zeros(3), np.zeros(3)
    s = t / T
    d = p1 - p0
    pos = p0 + d * (10 * s ** 3 - 15 * s ** 4 + 6 * s ** 5)
    vel = d * (30 * s ** 2 - 60 * s ** 3 + 30 * s ** 4) / T
    acc = d * (60 * s - 180 * s ** 2 + 120 * s ** 3) / T ** 2
    return pos, vel, acc


def check_command(command, hands, scenario):
    """Return the validated command as a float tuple (right-hand tasks keep the first two values), or a reason."""
    if hands not in HANDS_OF_TASK:
        return None, f"hands must be 'right' or 'both', got {hands!r}"
    try:
        c = np.asarray(command, dtype=float).ravel()
    except (TypeError, ValueError):
        return None, 'command is not numeric'
    need = 2 if hands == 'right' else 4
    if c.size not in ((2, 4) if hands == 'right' else (4,)):
        return None, f'a {hands!r} command has {need} values (X, Z per hand), got {c.size}'
    c = c[:need]
    if not np.isfinite(c).all():
        return None, 'command has NaN or infinite values'
    lo, hi = scenario.command_bounds(hands)
    if np.any(c < lo - 1e-12) or np.any(c > hi + 1e-12):
        return None, f'command {c.tolist()} is outside the bounds {lo.tolist()} .. {hi.tolist()}'
    return tuple(float(x) for x in c), None


class Evaluator:
    """In-process evaluator; caches one controller and one simulator per fault configuration."""

    def __init__(self, config=None):
        self.cfg = config if isinstance(config, Config) else load_config(config)
        self.desc = load_description()
        self.ctl = WholeBodyController(self.desc, self.cfg.wbc)
        self._sims = {}
        self._spheres = None
        self.q_start = start_pin(self.ctl.model, self.desc, self.cfg.scenario.start_posture)

    def model_spheres(self):
        """Return the controller model's sphere check (built on first use: only the sphere rule needs it)."""
        if self._spheres is None:
            from mtmb_ros.robot.spheres import ModelSpheres
            self._spheres = ModelSpheres(self.desc)
        return self._spheres

    def simulator(self, fault_set=None):
        key = fault_set
        if key not in self._sims:
            self._sims[key] = Simulator(self.cfg.sim, fault_set)
        return self._sims[key]

    # ----------------------------------------------------------------------------------------------------
    def _control(self, sim):
        """One control period: QP, actuation, physics. Returns False if the QP failed."""
        ctl = self.ctl
        if ctl.cfg.open_loop:
            ok = ctl.step()
            if ok:
                sim.set_targets(ctl.joint_positions())
        else:
            q, v = simmod.measured_pin_state(sim.state(), ctl)
            ok = ctl.step(q, v)
            if ok:
                sim.set_targets(ctl.torques())
        if ok:
            sim.step()
        return ok

    def prepare(self, situation):
        """Run ``situation`` to its fault time on the undamaged robot; set its snapshot.

        Returns None when it is usable, else the reason it is rejected (wall contact, fall, QP failure, or the
        active rule set's self-collision). ``situation.prefault`` records, for every self-collision rule, the
        event that would have rejected it under that rule (if any).
        """
        sc = self.cfg.scenario
        rules = sc.stop_rules
        spheres = self.model_spheres()
        situation.prefault = {}
        sim = self.simulator(None)
        sim.set_wall(situation.wall)
        ctl = self.ctl
        ctl.reset(self.q_start)
        sim.load(simmod.pin_to_robot_state(ctl, 0.0))
        p0 = {h: ctl.hand_position(h) for h in ('right', 'left')}
        p1 = {'right': p0['right'] + situation.right_offset, 'left': p0['left'] + situation.left_offset}
        steps = int(round(situation.fault_time / self.cfg.sim.control_dt))
        dt = self.cfg.sim.control_dt
        for k in range(steps):
            t = k * dt
            for h in ('right', 'left'):
                ctl.set_hand_target(h, *min_jerk(p0[h], p1[h], sc.posture_time, t))
            if not self._control(sim):
                return f'controller failure at {sim.data.time:.3f} s'
            if not sim.finite():
                return f'physics diverged at {sim.data.time:.3f} s'
            code, right, left = sim.contact_event()
            if right or left:
                return f'wall touched before the fault at {sim.data.time:.3f} s'
            if code == simmod.SELF and 'robot_meshes' not in situation.prefault:
                pairs = sim.contact_names(code)
                situation.prefault['robot_meshes'] = (f'self_collision (robot meshes) before the fault at '
                                                      f'{sim.data.time:.3f} s: ' + _pairs_text(pairs))
            elif code not in (simmod.OK, simmod.SELF):
                return f'{simmod.EVENT_STATUS[code]} before the fault at {sim.data.time:.3f} s'
            if 'model_spheres' not in situation.prefault:
                pair = spheres.first_collision(ctl.joint_positions())
                if pair is not None:
                    situation.prefault['model_spheres'] = (f'self_collision (model spheres) before the fault at '
                                                           f'{sim.data.time:.3f} s: {spheres.describe(pair)}')
            if rules in situation.prefault:
                return situation.prefault[rules]
            if simmod.height_mismatch(sim, ctl) > self.cfg.sim.height_gap:
                return f'fall (height gap) before the fault at {sim.data.time:.3f} s'
        situation.snapshot = Snapshot(sim.state(), ctl.get_state())
        return None

    def evaluate(self, situation, hands, command, max_time=None, lookahead=1, all_rules=False, on_step=None):
        """Evaluate ``command`` on the task (``situation``, ``hands``); never raises on a bad command.

        ``all_rules`` runs past every self-collision event and adds the outcome under each rule set
        (``result.outcomes``, see ``scenario/stop_rules.py``); the result itself is then the ``none`` rule's.

        The loop is the one the ROS nodes run, with the two sides in one process: the controller turns an
        :class:`Observation` into :class:`Output` (s), the simulation turns them into the next observation.
        ``lookahead`` > 1 makes the controller compute that many control periods per observation, as the wbc
        node does across processes (:meth:`ControllerSide.compute_ahead`); the result is the same, bit for bit.
        ``on_step(sim_side)``, if given, is called at the fault and after every control period (the renderer's
        recorder: :mod:`mtmb_ros.viz.record`); None costs nothing.
        """
        t0 = time.perf_counter()
        cmd, why = check_command(command, hands, self.cfg.scenario)
        if cmd is None:
            return invalid_result(situation.id, hands, command, why)
        if situation.snapshot is None:
            why = self.prepare(situation)
            if why is not None:
                raise ValueError(f'situation {situation.id} cannot be used: {why}')
        sim_side = SimulationSide(self)
        ctl_side = ControllerSide(self)
        obs = sim_side.start(situation, hands, cmd, max_time, all_rules=all_rules)
        ctl_side.start(situation, hands, cmd)
        step = None if on_step is None else (lambda: on_step(sim_side))
        if step is not None:
            step()
        while obs is not None:
            obs = sim_side.advance_many(ctl_side.compute_ahead(obs, lookahead), step)
        result = sim_side.result()
        result.wall_time = time.perf_counter() - t0
        return result


def _pairs_text(pairs):
    return ', '.join(f'{a}-{b}' for a, b in pairs[:4])


def invalid_result(situation_id, hands, command, why):
    """Return the :class:`EpisodeResult` of a command that is not simulated."""
    try:
        raw = tuple(float(x) for x in np.asarray(command, dtype=float).ravel())
    except (TypeError, ValueError):
        raw = ()
    return EpisodeResult(situation_id, str(hands), raw, 0.0, INVALID_COMMAND, events=[why])


@dataclass
class Observation:
    """What the simulation tells the controller after ``step`` control periods since the fault."""

    step: int
    touch_right: bool
    touch_left: bool
    state: object = None        # RobotState, for closed-loop control


@dataclass
class Output:
    """What the controller answers to the observation of ``step``."""

    step: int
    ok: bool
    command: np.ndarray         # position targets (position actuation) or torques, description order
    head_height: float
    base_height: float
    relaxed_steps: int = 0      # steps of the episode so far solved only after relaxing the QP's limits


class SimulationSide:
    """The simulator's half of an episode: stepping, first touches, stop rules, the result."""

    def __init__(self, evaluator):
        self.ev = evaluator
        self.sc = evaluator.cfg.scenario
        self.dt = evaluator.cfg.sim.control_dt

    def start(self, situation, hands, command, max_time=None, all_rules=False):
        """Load the fault-time snapshot on the damaged robot; return the first observation (step 0).

        ``max_time`` (s, total) overrides f_max for this episode, e.g. for a longer stability check.
        ``all_rules``: stop on no self-collision rule, record the first event of each (see :meth:`result`).
        """
        self.situation, self.hands, self.command = situation, hands, command
        self.max_time = self.sc.max_time if max_time is None else float(max_time)
        if not situation.fault_time < self.max_time:
            raise ValueError(f'max_time {self.max_time} s must be after the fault time {situation.fault_time} s')
        self.sim = sim = self.ev.simulator(situation.faults)
        sim.set_wall(situation.wall)
        sim.load(situation.snapshot.robot, ctrl=situation.snapshot.controller['q'][self.ev.ctl.q_idx])
        self.k = 0
        self.steps = int(round((self.max_time - situation.fault_time) / self.dt))
        self.reached, self.events = {}, []
        self.status, self.t_stop = TIMEOUT, self.max_time
        self.relaxed, self.new_touch = 0, False
        self.all_rules = all_rules
        self.rules = None if all_rules else self.sc.stop_rules
        use_spheres = all_rules or self.rules == 'model_spheres'
        self.spheres = self.ev.model_spheres() if use_spheres else None
        self.first, self.touches = {}, {}
        self.end = stop_rules.Event(self.steps, 'timeout', TIMEOUT, self.max_time, 'timeout')
        return self._observe(False, False)

    def _observe(self, right, left):
        st = self.sim.state() if not self.ev.cfg.wbc.open_loop else None
        return Observation(self.k, right, left, st)

    def _stop(self, status, t, event, kind):
        self.status, self.t_stop = status, t
        self.events.append(event)
        self.end = stop_rules.Event(self.k, kind, status, t, event)
        return None

    def abort(self, status, why):
        """End the episode now with ``status`` (its controller is gone, say); :meth:`result` then reports it."""
        self._stop(status, self.situation.fault_time + self.k * self.dt, why, 'controller_failure')

    def _self_collision(self, rule, t, text):
        """Record the first event of a self-collision ``rule``; True when it stops this episode."""
        if rule not in self.first:
            self.first[rule] = stop_rules.Event(self.k, rule, SELF_COLLISION, t, text)
        return rule == self.rules

    def advance(self, out):
        """Apply the controller's output, step; return the next observation, or None when the episode ends."""
        sim, wall = self.sim, self.situation.wall
        t_now = self.situation.fault_time + self.k * self.dt
        if out.step != self.k:
            raise ValueError(f'controller output for step {out.step}, expected {self.k}')
        if not out.ok:
            return self._stop(CONTROLLER_FAILURE, t_now, f'QP failed at {t_now:.3f} s', 'controller_failure')
        self.relaxed = out.relaxed_steps
        self.new_touch = False
        sim.set_targets(out.command)
        sim.step()
        self.k += 1
        t = self.situation.fault_time + self.k * self.dt
        if not sim.finite():
            return self._stop(CONTROLLER_FAILURE, t, f'physics diverged at {t:.3f} s', 'diverged')
        code, right, left = sim.contact_event()
        for h, touch in (('right', right), ('left', left)):
            if touch and h not in self.reached:
                self.new_touch = True       # the controller switches this hand to contact on this observation
                self.reached[h] = tuple(float(x) for x in wall.to_wall(sim.hand_position(h)))
                self.touches[h] = (self.k, self.reached[h])
                x, z = self.reached[h]
                self.events.append(f'{h} hand on the wall at {t:.3f} s, X={x:.3f} Z={z:.3f}')
        if code == simmod.FALL or code == simmod.WALL_BAD:
            status = simmod.EVENT_STATUS[code]
            return self._stop(status, t, f'{status} at {t:.3f} s: ' + _pairs_text(sim.contact_names(code)), 'contact')
        if code == simmod.SELF and 'robot_meshes' not in self.first:
            text = f'self_collision (robot meshes) at {t:.3f} s: ' + _pairs_text(sim.contact_names(code))
            if self._self_collision('robot_meshes', t, text):
                return self._stop(SELF_COLLISION, t, text, 'robot_meshes')
        if self.spheres is not None and 'model_spheres' not in self.first:
            q = out.command if self.ev.cfg.wbc.open_loop else self.sim.state().q
            pair = self.spheres.first_collision(q)
            if pair is not None:
                text = f'self_collision (model spheres) at {t:.3f} s: {self.spheres.describe(pair)}'
                if self._self_collision('model_spheres', t, text):
                    return self._stop(SELF_COLLISION, t, text, 'model_spheres')
        gap = max(abs(sim.head_height - out.head_height), abs(sim.base_height - out.base_height))
        if gap > self.ev.cfg.sim.height_gap:
            return self._stop(FALL, t, f'fall at {t:.3f} s: height gap {gap:.2f} m between robot and model',
                              'height_gap')
        if self.k >= self.steps:
            return None
        return self._observe(right, left)

    def advance_many(self, outs, on_step=None):
        """Apply consecutive outputs (from :meth:`ControllerSide.compute_ahead`), calling ``on_step()`` after each.

        Returns the next observation, or None when the episode ends. It stops early at a hand's first wall
        touch, which the controller did not foresee: the rest of ``outs`` assumed none, and that observation
        makes the controller roll back to it.
        """
        for out in outs:
            obs = self.advance(out)
            if on_step is not None:
                on_step()
            if obs is None or self.new_touch:
                return obs
        return obs

    def result(self, relaxed_steps=None):
        """Return the :class:`EpisodeResult` of the episode that ended.

        ``relaxed_steps`` defaults to the count the last applied output carried.
        """
        active = HANDS_OF_TASK[self.hands]
        events = list(self.events)
        relaxed_steps = self.relaxed if relaxed_steps is None else relaxed_steps
        if relaxed_steps:
            events.append(f'QP solved with relaxed joint and torque limits on {relaxed_steps} step(s)')
        cells = None
        if all(h in self.reached for h in active):
            cs = self.sc.cell_size
            cells = tuple(int(math.floor(v / cs)) for h in active for v in self.reached[h])
        outcomes = None
        if self.all_rules:
            events += [e.text for e in self.first.values()]
            outcomes = {rule: stop_rules.derive(self.end, self.first, self.touches, active, self.sc.cell_size, rule)
                        for rule in stop_rules.RULE_SETS}
        return EpisodeResult(self.situation.id, self.hands, self.command, float(round(self.t_stop, 9)),
                             self.status, {h: self.reached[h] for h in active if h in self.reached}, cells,
                             events, outcomes=outcomes)


class ControllerSide:
    """The controller's half of an episode: contact switches, wall targets, one QP per observation."""

    def __init__(self, evaluator):
        self.ev = evaluator
        self.ctl = evaluator.ctl
        self.sc = evaluator.cfg.scenario
        self.dt = evaluator.cfg.sim.control_dt

    def start(self, situation, hands, command):
        """Restore the fault-time controller state and compute the wall target(s) of ``command``."""
        self.situation = situation
        self.ctl.set_state(situation.snapshot.controller)
        self.active = HANDS_OF_TASK[hands]
        wall = situation.wall
        self.targets = {h: wall.to_world(command[2 * i], command[2 * i + 1], self.sc.target_offset)
                        for i, h in enumerate(self.active)}
        self.starts = {}
        self.touched = set()        # hands whose first wall touch the controller has seen
        self.next_step, self.checkpoints = 0, {}

    def compute_ahead(self, obs, periods=1):
        """Answer ``obs`` and the ``periods - 1`` control periods after it; return the list of outputs.

        In open loop the controller never reads the robot's state: its only input is a hand's first wall touch.
        The periods after ``obs`` are computed on the assumption that no hand touches the wall for the first
        time (the list stops early at a failed QP). If one does, the simulation stops applying the list there and
        sends that step's observation: the controller then rolls back to its checkpoint of that step and goes on
        from it, exactly as if it had computed one step per observation (the touch restarts the QP cold either
        way, see ``WholeBodyController.set_hand_contact``). Lists start after step 1 (which sets the reach's
        start) and never in closed loop, which needs every measured state.
        """
        ctl, k = self.ctl, obs.step
        if k < self.next_step:
            cp = self.checkpoints.get(k)
            if cp is None:
                raise ValueError(f'observation of step {k}: no checkpoint (next step {self.next_step})')
            touches = (('right', obs.touch_right), ('left', obs.touch_left))
            if not any(t and h not in self.touched for h, t in touches):
                raise ValueError(f'observation of step {k} before the next step {self.next_step} without a '
                                 'first touch: the computed steps would not be exact')
            ctl.rollback(cp)
        elif k != self.next_step:
            raise ValueError(f'observation of step {k}, expected {self.next_step}')
        self.checkpoints.clear()
        outs = [self.compute(obs)]
        n = periods if ctl.cfg.open_loop and k >= 1 else 1
        while len(outs) < n and outs[-1].ok:
            j = k + len(outs)
            self.checkpoints[j] = ctl.checkpoint()
            outs.append(self.compute(Observation(j, 'right' in self.touched, 'left' in self.touched)))
        self.next_step = k + len(outs)
        return outs

    def compute(self, obs):
        """Answer ``obs`` with the next servo targets (or torques)."""
        ctl, k = self.ctl, obs.step
        normal = self.situation.wall.normal
        for h, touch in (('right', obs.touch_right), ('left', obs.touch_left)):
            if touch and h not in self.touched:
                self.touched.add(h)
                if ctl.in_contact(h):           # a reflex contact: its reference moves to where it touched
                    ctl.move_hand_contact(h)
                else:
                    ctl.set_hand_contact(h, normal)
        if k == 1:   # the targets arrive one control period after the fault (D-Reflex: 4.002 s)
            self.starts = {h: ctl.hand_position(h) for h in self.active}
            if ctl.cfg.hand_contact == 'reflex':
                for h in self.active:
                    if h not in self.touched:
                        ctl.set_hand_contact(h, normal, ref=self.targets[h])
        if k >= 1:
            tk = (k - 1) * self.dt
            for h in self.active:
                if not ctl.in_contact(h):
                    ctl.set_hand_target(h, *min_jerk(self.starts[h], self.targets[h], self.sc.reach_time, tk))
        if ctl.cfg.open_loop:
            ok = ctl.step()
            u = ctl.joint_positions() if ok else None
        else:
            q, v = simmod.measured_pin_state(obs.state, ctl)
            ok = ctl.step(q, v)
            u = ctl.torques() if ok else None
        return Output(k, ok, u, ctl.head_height, ctl.base_height, ctl.relaxed_steps)


_DEFAULT = None


def evaluate(situation, hands, command, config=None):
    """Module-level convenience over a process-wide default :class:`Evaluator`."""
    global _DEFAULT
    if _DEFAULT is None or config is not None:
        _DEFAULT = Evaluator(config)
    return _DEFAULT.evaluate(situation, hands, command)
