"""Episodes: evaluate a command (target contact position(s) on the wall) on a task, in-process.

``Evaluator(cfg).evaluate(situation, hands, command)`` restarts the situation at its fault-time snapshot on the
damaged robot, gives the controller the wall target(s) one control period after the fault (as D-Reflex, at
4.002 s), and runs until a stop rule fires or ``max_time`` (f_max = 10 s) is reached. It returns an
:class:`~mtmb_ros.scenario.result.EpisodeResult`: fitness (time of the stop event), the *reached* contact
position of each hand (wall coordinates of the gripper frame at its first wall contact), the behaviour cell(s)
and a status. The same inputs give the same result, bit for bit: the QP solver starts cold at every episode.
The loop is the two halves of :mod:`mtmb_ros.scenario.lockstep` in one process.
"""

import json
import time
from typing import Any, Callable, Dict, Iterable, Optional, Union

from mtmb_ros.control.config import WbcConfig
from mtmb_ros.control.wbc import WholeBodyController
from mtmb_ros.robot.faults import FaultSet
from mtmb_ros.robot.model import load_description, start_pin
from mtmb_ros.robot.spheres import ModelSpheres
from mtmb_ros.scenario import stop_rules
from mtmb_ros.scenario.command import check_command
from mtmb_ros.scenario.lockstep import ControllerSide, EpisodeConfig, meshes_of, Observation, SimulationSide
from mtmb_ros.scenario.min_jerk import min_jerk
from mtmb_ros.scenario.result import EpisodeResult, invalid_result
from mtmb_ros.scenario.situation import ScenarioConfig, Situation, Snapshot
from mtmb_ros.sim import simulator as simmod
from mtmb_ros.sim.simulator import SimConfig, Simulator


class Evaluator:
    """In-process evaluator; caches one controller and one simulator per fault configuration."""

    def __init__(self, cfg: EpisodeConfig, all_rules: Union[bool, Iterable[str]] = False) -> None:
        """Evaluate on ``cfg``; ``all_rules`` sees the events of every rule set (True) or of the rule sets named.

        Those are the outcomes ``evaluate(all_rules=True)`` adds (fewer rule sets cost fewer checks).

        Robot-robot contacts are looked for when a rule that reads them (``robot_meshes``) is active or among
        ``all_rules``: without ``simulation.self_contacts`` they are detected with no force
        (``Simulator(detect_self=True)``), at the cost of one collision pass per control period.
        """
        if not (isinstance(getattr(cfg, 'sim', None), SimConfig) and isinstance(getattr(cfg, 'wbc', None), WbcConfig)
                and isinstance(getattr(cfg, 'scenario', None), ScenarioConfig)):
            raise TypeError(f'Evaluator takes a Config (mtmb_ros.config.load_config), got {type(cfg).__name__}')
        self.cfg = cfg
        self.all_rules = stop_rules.watched(all_rules)
        active = stop_rules.rules_of(self.all_rules + (cfg.scenario.stop_rules,))
        self.detect_self = any(r.self_contacts for r in active)
        self.desc = load_description()
        self.ctl = WholeBodyController(self.desc, self.cfg.wbc)
        self._sims: Dict[Optional[FaultSet], Simulator] = {}
        self._spheres: Optional[ModelSpheres] = None
        self._prepared: Dict[str, Situation] = {}     # situation parameters (JSON) -> the prepared Situation
        self.q_start = start_pin(self.ctl.model, self.desc, self.cfg.scenario.start_posture)

    def model_spheres(self) -> ModelSpheres:
        """Return the controller model's sphere check (built on first use: only the sphere rule needs it)."""
        if self._spheres is None:
            self._spheres = ModelSpheres(self.desc)
        return self._spheres

    def simulator(self, fault_set: Optional[FaultSet] = None) -> Simulator:
        """Return the simulator of the robot with ``fault_set`` (None: undamaged), made on first use."""
        key = fault_set
        if key not in self._sims:
            self._sims[key] = Simulator(self.cfg.sim, fault_set, detect_self=self.detect_self)
        return self._sims[key]

    # ----------------------------------------------------------------------------------------------------
    def _control(self, sim: Simulator) -> bool:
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

    def prepare(self, situation: Situation) -> Optional[str]:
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
            if code not in (simmod.OK, simmod.SELF):
                return f'{simmod.EVENT_STATUS[code]} before the fault at {sim.data.time:.3f} s'
            # Every rule's first event is recorded, whichever rule set is active.
            looking = [r for r in stop_rules.RULES.values() if r.name not in situation.prefault]
            if looking:
                probe = stop_rules.Probe(sim.data.time, meshes_of(sim, code), ctl.joint_positions, spheres,
                                         any(r.every_pair for r in looking))
                for rule, detail in stop_rules.detect(looking, probe):
                    situation.prefault[rule.name] = stop_rules.event_text(rule, sim.data.time, detail, True)
            if rules in situation.prefault:
                return situation.prefault[rules]
            if simmod.height_mismatch(sim, ctl) > self.cfg.sim.height_gap:
                return f'fall (height gap) before the fault at {sim.data.time:.3f} s'
        situation.snapshot = Snapshot(sim.state(), ctl.get_state())
        return None

    def prepared(self, situation: Situation) -> Situation:
        """Return the prepared situation with the parameters of ``situation`` (prepared once, then cached).

        For the nodes, which get each situation as a message, a new object every time. ``ValueError`` if it
        cannot be used: a fault on a joint the robot does not have, or a rejection before the fault.
        """
        unknown = sorted({f.joint for f in situation.faults.faults} - set(self.desc.joint_names))
        if unknown:
            raise ValueError(f'situation faults: unknown joint(s) {unknown}')
        key = json.dumps(situation.describe(), sort_keys=True)
        if key not in self._prepared:
            why = self.prepare(situation)
            if why is not None:
                raise ValueError(f'situation rejected: {why}')
            self._prepared[key] = situation
        return self._prepared[key]

    def evaluate(self, situation: Situation, hands: str, command: Any, max_time: Optional[float] = None,
                 lookahead: int = 1, all_rules: bool = False,
                 on_step: Optional[Callable[[SimulationSide], None]] = None) -> EpisodeResult:
        """Evaluate ``command`` on the task (``situation``, ``hands``); never raises on a bad command.

        ``all_rules`` runs past every self-collision event and adds the outcome under each rule set
        (``result.outcomes``, see ``scenario/stop_rules.py``); the result itself is then the ``none`` rule's.

        The loop is the one the ROS nodes run, with the two sides of :mod:`mtmb_ros.scenario.lockstep` in one
        process: the controller turns an ``Observation`` into ``Output`` (s), the simulation turns them into the
        next observation. ``lookahead`` > 1 makes the controller compute that many control periods per
        observation, as the wbc node does across processes (``ControllerSide.compute_ahead``); the result is the
        same, bit for bit.
        ``on_step(sim_side)``, if given, is called at the fault and after every control period (the renderer's
        recorder: :mod:`mtmb_ros.viz.record`); None costs nothing.
        """
        if all_rules and not self.all_rules:
            raise ValueError('evaluate(all_rules=True) needs an Evaluator(cfg, all_rules=True): it alone sees '
                             'the events of every rule set')
        t0 = time.perf_counter()
        cmd, why = check_command(command, hands, self.cfg.scenario)
        if cmd is None:
            return invalid_result(situation.id, hands, command, str(why))
        if situation.snapshot is None:
            why = self.prepare(situation)
            if why is not None:
                raise ValueError(f'situation {situation.id} cannot be used: {why}')
        sim_side = SimulationSide(self)
        ctl_side = ControllerSide(self)
        obs: Optional[Observation] = sim_side.start(situation, hands, cmd, max_time,
                                                    all_rules=self.all_rules if all_rules else False)
        ctl_side.start(situation, hands, cmd)
        step = None if on_step is None else (lambda: on_step(sim_side))
        if step is not None:
            step()
        while obs is not None:
            obs = sim_side.advance_many(ctl_side.compute_ahead(obs, lookahead), step)
        result = sim_side.result()
        result.wall_time = time.perf_counter() - t0
        return result
