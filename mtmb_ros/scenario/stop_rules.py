"""Stop rules: which events end an episode, and the outcome of one episode under every rule set.

Every rule set stops an episode at D-Reflex's events (``damage_run.cpp``): a fall (the floor touched by
anything but a foot, or a head / base height gap between robot and model), a forbidden wall contact (the wall
touched by anything but the grippers and arms), and also at a controller failure or the timeout (f_max). They
differ in what counts as the paper's "auto-collision":

- ``robot_meshes``: two bodies of the *simulated* robot touch (MuJoCo contacts between collision meshes, SRDF
  pairs excluded). Without ``simulation.self_contacts`` the contacts are detected and exert no force; up to the
  first one the motion is the same either way, so the rule gives the same outcome with or without them;
- ``model_spheres``: two spheres of different members overlap on the *controller's* undamaged model (inria_wbc's
  model collision check, ``robot/spheres.py``): what the controller commands, not what the damaged leg does;
- ``arm_spheres``: the same check between the left arm and the right arm (each with its gripper) only: the
  paper's "self-collision between the two arms", which makes using both hands deceptive;
- ``none``: no self-collision rule (D-Reflex's data generation).

Stopping is the only effect of a rule: the simulation up to a stop is the same under every rule set. So one
episode that runs past every self-collision event (``Evaluator.evaluate(..., all_rules=True)``) and records
the first event of each rule gives the outcome under each rule set (:func:`derive`), equal to an episode run
with that rule set (tested).
"""

from dataclasses import dataclass
import math
from typing import Any, Collection, Dict, Iterable, Mapping, Tuple, Union

RULE_SETS = ('arm_spheres', 'model_spheres', 'none', 'robot_meshes')
SPHERE_RULES = ('model_spheres', 'arm_spheres')     # the rules of the controller model's sphere check
SPHERE_WORDS = ('model spheres', 'arm spheres')     # their events' words
# Within one control period the events are checked in this order; the first one checked wins a tie.
ORDER = ('diverged', 'contact', 'robot_meshes', 'model_spheres', 'arm_spheres', 'height_gap', 'controller_failure',
         'timeout')


def watched(all_rules: Union[bool, Iterable[str], None]) -> Tuple[str, ...]:
    """Return the rule sets an all-rules episode records: every one (True), none (False), or those named."""
    if all_rules is True:
        return RULE_SETS
    if not all_rules or all_rules is False:
        return ()
    names = tuple(all_rules)
    for n in names:
        check_rule_set(n)
    return tuple(r for r in RULE_SETS if r in names)


def check_rule_set(name: str) -> str:
    """Return ``name`` if it is a rule set, else raise ``ValueError``."""
    if name not in RULE_SETS:
        raise ValueError(f'scenario.stop_rules must be one of {list(RULE_SETS)}, got {name!r}')
    return name


@dataclass(frozen=True)
class Event:
    """An event at control period ``step`` after the fault, of ``kind`` (one of :data:`ORDER`)."""

    step: int
    kind: str
    status: str
    time: float
    text: str

    def key(self) -> Tuple[int, int]:
        """Return the event's place in an episode: its step, then its kind's place in :data:`ORDER`."""
        return (self.step, ORDER.index(self.kind))


def derive(end: Event, first: Mapping[str, Event], touches: Mapping[str, Tuple[int, Tuple[float, ...]]],
           active: Collection[str], cell_size: float, rule: str) -> Dict[str, Any]:
    """Outcome under ``rule`` of an episode that ran past the self-collision events.

    ``end`` is the :class:`Event` that ended it (a fall, a forbidden contact, a failure or the timeout),
    ``first`` the first :class:`Event` of each self-collision rule seen before that, ``touches`` maps a hand to
    ``(step, (X, Z))`` of its first wall contact, ``active`` the hands of the task. Returns a dict with
    ``fitness``, ``status``, ``reached``, ``cells`` and ``event`` (the stop's text).
    """
    stop = end
    ev = first.get(rule)
    if ev is not None and ev.key() < end.key():
        stop = ev
    reached = {h: p for h, (k, p) in touches.items() if h in active and k <= stop.step}
    cells = None
    if all(h in reached for h in active):
        cells = [int(math.floor(v / cell_size)) for h in active for v in reached[h]]
    return {'fitness': float(round(stop.time, 9)), 'status': stop.status,
            'reached': {h: list(p) for h, p in reached.items()}, 'cells': cells, 'event': stop.text}
