"""The two halves of an episode in lockstep: the simulation's and the controller's.

:class:`SimulationSide` turns the controller's :class:`Output` (s) into the next :class:`Observation`;
:class:`ControllerSide` turns an observation into outputs. The :class:`~mtmb_ros.scenario.episode.Evaluator`
runs both in one process; the sim node and the wbc node run one each and exchange the same objects as
messages (or in-process in a composed worker), so an episode over ROS gives the in-process result bit for bit.
"""

from dataclasses import dataclass
from typing import Any, Callable, Dict, List, Optional, Protocol, Sequence, Set, Tuple, Union

import numpy as np

from mtmb_ros.control.config import WbcConfig
from mtmb_ros.robot.faults import FaultSet
from mtmb_ros.robot.spheres import ModelSpheres
from mtmb_ros.scenario import stop_rules
from mtmb_ros.scenario.command import hand_targets, HANDS_OF_TASK
from mtmb_ros.scenario.min_jerk import min_jerk
from mtmb_ros.scenario.result import CellMap, CONTROLLER_FAILURE, EpisodeResult, FALL, SELF_COLLISION, TIMEOUT
from mtmb_ros.scenario.situation import ScenarioConfig, Situation
from mtmb_ros.sim import simulator as simmod
from mtmb_ros.sim.simulator import RobotState, SimConfig, Simulator


class EpisodeConfig(Protocol):
    """The sections of the configuration an episode reads (a :class:`mtmb_ros.config.Config` has them).

    The scenario sits below the configuration: it takes the sections, not the root config module.
    """

    sim: SimConfig
    wbc: WbcConfig
    scenario: ScenarioConfig

    @property
    def behavior(self) -> CellMap:
        """Return what makes the cells of reached points (the experiment's behaviour space)."""


class Host(Protocol):
    """What the two sides use of the :class:`~mtmb_ros.scenario.episode.Evaluator` that runs them."""

    @property
    def cfg(self) -> EpisodeConfig:
        """Return the configuration sections of the episodes."""

    @property
    def ctl(self) -> Any:
        """Return the whole-body controller (``WholeBodyController``)."""

    def simulator(self, fault_set: Optional[FaultSet] = None) -> Simulator:
        """Return the simulator of the robot with ``fault_set``."""

    def model_spheres(self) -> ModelSpheres:
        """Return the controller model's sphere check."""


def pairs_text(pairs: Sequence[Tuple[str, str]]) -> str:
    """Return the first contact pairs of an event as text (``a-b, c-d``)."""
    return ', '.join(f'{a}-{b}' for a, b in pairs[:4])


def meshes_of(sim: Simulator, code: int) -> Callable[[], Optional[str]]:
    """Return the ``meshes`` of a :class:`~mtmb_ros.scenario.stop_rules.Probe`: the robot-robot pairs' text."""
    return lambda: pairs_text(sim.contact_names(code)) if code == simmod.SELF else None


@dataclass
class Observation:
    """What the simulation tells the controller after ``step`` control periods since the fault."""

    step: int
    touch_right: bool
    touch_left: bool
    state: Optional[RobotState] = None        # for closed-loop control


@dataclass
class Output:
    """What the controller answers to the observation of ``step``."""

    step: int
    ok: bool
    # Position targets (position actuation) or torques, description order; None when the QP failed.
    command: Optional[np.ndarray]
    head_height: float
    base_height: float
    relaxed_steps: int = 0      # steps of the episode so far solved only after relaxing the QP's limits


class SimulationSide:
    """The simulator's half of an episode: stepping, first touches, stop rules, the result."""

    def __init__(self, evaluator: Host) -> None:
        self.ev = evaluator
        self.sc = evaluator.cfg.scenario
        self.dt = evaluator.cfg.sim.control_dt

    def start(self, situation: Situation, hands: str, command: Tuple[float, ...], max_time: Optional[float] = None,
              all_rules: Union[bool, Sequence[str]] = False) -> Observation:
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
        self.reached: Dict[str, Tuple[float, ...]] = {}
        self.events: List[str] = []
        self.status, self.t_stop = TIMEOUT, self.max_time
        self.relaxed, self.new_touch = 0, False
        self.watch = stop_rules.watched(all_rules)      # the rule sets whose outcomes the result records
        self.all_rules = bool(self.watch)
        self.rules: Optional[str] = None if self.all_rules else self.sc.stop_rules
        use_spheres = any(r.spheres for r in stop_rules.rules_of(self.watch + (self.rules,)))
        self.spheres: Optional[ModelSpheres] = self.ev.model_spheres() if use_spheres else None
        self.first: Dict[str, stop_rules.Event] = {}
        self.touches: Dict[str, Tuple[int, Tuple[float, ...]]] = {}
        self.end = stop_rules.Event(self.steps, 'timeout', TIMEOUT, self.max_time, 'timeout')
        self._look()
        self._command: Any = None           # the servo targets of the output being applied (open loop)
        self._model_q: Callable[[], Any] = ((lambda: self._command) if self.ev.cfg.wbc.open_loop
                                            else (lambda: self.sim.state().q))
        return self._observe(False, False)

    def _look(self) -> None:
        """Set the rules still to fire: a costly one only if this episode stops on it or records its outcome."""
        self.looking: List[stop_rules.StopRule] = [
            r for r in stop_rules.RULES.values() if r.name not in self.first
            and (not r.costly or r.name in self.watch or r.name == self.rules)]
        self._every_pair = any(r.every_pair for r in self.looking)

    def _observe(self, right: bool, left: bool) -> Observation:
        st = self.sim.state() if not self.ev.cfg.wbc.open_loop else None
        return Observation(self.k, right, left, st)

    def _stop(self, status: str, t: float, event: str, kind: str) -> Optional[Observation]:
        """End the episode with ``status`` at ``t``; return None (no next observation), for :meth:`advance`."""
        self.status, self.t_stop = status, t
        self.events.append(event)
        self.end = stop_rules.Event(self.k, kind, status, t, event)
        return None

    def abort(self, status: str, why: str) -> None:
        """End the episode now with ``status`` (its controller is gone, say); :meth:`result` then reports it."""
        self._stop(status, self.situation.fault_time + self.k * self.dt, why, 'controller_failure')

    def _self_collision(self, rule: str, t: float, text: str) -> bool:
        """Record the first event of a self-collision ``rule``; True when it stops this episode."""
        if rule not in self.first:
            self.first[rule] = stop_rules.Event(self.k, rule, SELF_COLLISION, t, text)
            self._look()            # (a new list: the one being looked through stays as it is)
        return rule == self.rules

    def advance(self, out: Output) -> Optional[Observation]:
        """Apply the controller's output, step; return the next observation, or None when the episode ends."""
        sim, wall = self.sim, self.situation.wall
        t_now = self.situation.fault_time + self.k * self.dt
        if out.step != self.k:
            raise ValueError(f'controller output for step {out.step}, expected {self.k}')
        if not out.ok:
            return self._stop(CONTROLLER_FAILURE, t_now, f'QP failed at {t_now:.3f} s', 'controller_failure')
        self.relaxed = out.relaxed_steps
        self.new_touch = False
        assert out.command is not None      # an output that is ok carries its command
        sim.set_targets(out.command)
        sim.step()
        self.k += 1
        t = self.situation.fault_time + self.k * self.dt
        if not sim.finite():
            return self._stop(CONTROLLER_FAILURE, t, f'physics diverged at {t:.3f} s', 'diverged')
        code, right, left = sim.contact_event()
        for h, touch in ((('right', right), ('left', left)) if right or left else ()):
            if touch and h not in self.reached:
                self.new_touch = True       # the controller switches this hand to contact on this observation
                if not self.reached:
                    sim.harden_friction()   # friction_from: touch
                self.reached[h] = tuple(float(x) for x in wall.to_wall(sim.hand_position(h)))
                self.touches[h] = (self.k, self.reached[h])
                x, z = self.reached[h]
                self.events.append(f'{h} hand on the wall at {t:.3f} s, X={x:.3f} Z={z:.3f}')
        if code == simmod.FALL or code == simmod.WALL_BAD:
            status = simmod.EVENT_STATUS[code]
            return self._stop(status, t, f'{status} at {t:.3f} s: ' + pairs_text(sim.contact_names(code)), 'contact')
        looking = self.looking
        if looking:
            self._command = out.command
            probe = stop_rules.Probe(t, meshes_of(sim, code), self._model_q, self.spheres, self._every_pair)
            for rule, detail in stop_rules.detect(looking, probe):
                text = stop_rules.event_text(rule, t, detail)
                if self._self_collision(rule.name, t, text):
                    return self._stop(SELF_COLLISION, t, text, rule.name)
        gap = max(abs(sim.head_height - out.head_height), abs(sim.base_height - out.base_height))
        if gap > self.ev.cfg.sim.height_gap:
            return self._stop(FALL, t, f'fall at {t:.3f} s: height gap {gap:.2f} m between robot and model',
                              'height_gap')
        if self.k >= self.steps:
            return None
        return self._observe(right, left)

    def advance_many(self, outs: Sequence[Output],
                     on_step: Optional[Callable[[], None]] = None) -> Optional[Observation]:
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

    def result(self, relaxed_steps: Optional[int] = None) -> EpisodeResult:
        """Return the :class:`EpisodeResult` of the episode that ended.

        ``relaxed_steps`` defaults to the count the last applied output carried.
        """
        active = HANDS_OF_TASK[self.hands]
        events = list(self.events)
        relaxed_steps = self.relaxed if relaxed_steps is None else relaxed_steps
        if relaxed_steps:
            events.append(f'QP solved with relaxed joint and torque limits on {relaxed_steps} step(s)')
        behavior = self.ev.cfg.behavior
        cells = behavior.cells(self.reached, active)
        outcomes = None
        if self.all_rules:
            events += [e.text for e in self.first.values()]
            outcomes = {rule: stop_rules.derive(self.end, self.first, self.touches, active, behavior, rule)
                        for rule in self.watch}
        return EpisodeResult(self.situation.id, self.hands, self.command, float(round(self.t_stop, 9)),
                             self.status, {h: self.reached[h] for h in active if h in self.reached}, cells,
                             events, outcomes=outcomes)


class ControllerSide:
    """The controller's half of an episode: contact switches, wall targets, one QP per observation."""

    def __init__(self, evaluator: Host) -> None:
        self.ev = evaluator
        self.ctl = evaluator.ctl
        self.sc = evaluator.cfg.scenario
        self.dt = evaluator.cfg.sim.control_dt

    def start(self, situation: Situation, hands: str, command: Sequence[float]) -> None:
        """Restore the fault-time controller state and compute the wall target(s) of ``command``."""
        self.situation = situation
        self.normal = situation.wall.normal
        self.ctl.set_state(situation.snapshot.controller)
        self.active = HANDS_OF_TASK[hands]
        self.targets = hand_targets(situation.wall, hands, command, self.sc.target_offset)
        self.starts: Dict[str, np.ndarray] = {}
        self.touched: Set[str] = set()        # hands whose first wall touch the controller has seen
        self.next_step = 0
        self.checkpoints: Dict[int, Any] = {}

    def compute_ahead(self, obs: Observation, periods: int = 1) -> List[Output]:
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

    def compute(self, obs: Observation) -> Output:
        """Answer ``obs`` with the next servo targets (or torques)."""
        ctl, k = self.ctl, obs.step
        normal = self.normal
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
                        ctl.set_hand_contact(h, normal, ref=self.targets[h], rot=ctl.reflex_rotation(h))
        # A step target (reach_time 0, D-Reflex's) is set once; a minimum-jerk reach moves it every period.
        if k == 1 or (k > 1 and self.sc.reach_time > 0):
            tk = (k - 1) * self.dt
            for h in self.active:
                if not ctl.in_contact(h):
                    ctl.set_hand_target(h, *min_jerk(self.starts[h], self.targets[h], self.sc.reach_time, tk))
        if ctl.cfg.open_loop:
            ok = ctl.step()
            u = ctl.joint_positions() if ok else None
        else:
            assert obs.state is not None       # closed loop: every observation carries the measured state
            q, v = simmod.measured_pin_state(obs.state, ctl)
            ok = ctl.step(q, v)
            u = ctl.torques() if ok else None
        return Output(k, ok, u, ctl.head_height, ctl.base_height, ctl.relaxed_steps)
