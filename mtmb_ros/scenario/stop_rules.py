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

A rule is a :class:`StopRule` subclass registered with ``@register``: its name, the words of its events and
:meth:`StopRule.fire`, which reads a :class:`Probe` (the state of one control period). The preparation of a
situation (``Evaluator.prepare``) and the episode loop (``SimulationSide.advance``) look for the rules with
:func:`detect`; what a rule needs of the simulator (robot-robot contact detection, the controller model's
spheres) it declares, and the evaluator provides it.
"""

import contextlib
from dataclasses import dataclass
from typing import Any, Callable, ClassVar, Dict, Iterable, Iterator, List, Mapping, Optional, Sequence, Tuple, \
    Type, TypeVar, Union

from mtmb_ros.scenario.result import CellMap, RuleOutcome

#: The one rule set without a self-collision rule.
NO_RULE = 'none'


class Probe:
    """What the rules read at one control period: the time, the robot's self-contacts, the model's spheres.

    ``meshes()`` returns the text of the simulated robot's robot-robot contact pairs (None: no such contact);
    ``q()`` the controller model's joint positions; ``spheres`` the model's sphere check (or None when no
    rule looked for needs it); ``full``: the sphere rules looked for need every member pair, not only the arms'.
    The sphere check runs at most once per probe, when a rule first asks.
    """

    def __init__(self, t: float, meshes: Callable[[], Optional[str]], q: Callable[[], Any], spheres: Any,
                 full: bool) -> None:
        self.t, self.meshes, self.q, self.spheres, self.full = t, meshes, q, spheres, full
        self._pairs: Optional[Tuple[Any, Any]] = None

    def sphere_pairs(self) -> Tuple[Any, Any]:
        """Return (the first overlapping pair of any two members, the first of the two arms), each or None."""
        if self._pairs is None:
            assert self.spheres is not None, 'a sphere rule is looked for without the sphere check'
            # Every pair while a rule needs them; else the arms' pairs alone (a sixth of the cost).
            self._pairs = (self.spheres.collisions(self.q()) if self.full
                           else (None, self.spheres.first_arm_collision(self.q())))
        return self._pairs


class StopRule:
    """A self-collision rule: its rule set's name, the words of its events, and its detection."""

    name: ClassVar[str] = ''
    words: ClassVar[str] = ''                  # 'self_collision (<words>) at <t> s: <detail>'
    self_contacts: ClassVar[bool] = False      # the simulator must detect robot-robot contacts
    spheres: ClassVar[bool] = False            # it reads the controller model's spheres
    every_pair: ClassVar[bool] = False         # of those, every member pair (not only the arms')
    costly: ClassVar[bool] = False             # looked for only by the episodes it stops or whose outcome it gives

    def fire(self, probe: Probe) -> Optional[str]:
        """Return the detail of this rule's event at ``probe`` (the pairs that touch), or None."""
        raise NotImplementedError


#: The registered rules, in the order they are looked for within one control period.
RULES: Dict[str, StopRule] = {}
R = TypeVar('R', bound=Type[StopRule])
# Filled by register(): the rule sets, and the order of an episode's events within one control period (the
# first one checked wins a tie).
RULE_SETS: Tuple[str, ...] = (NO_RULE,)
ORDER: Tuple[str, ...] = ()


def _derive_names() -> None:
    global RULE_SETS, ORDER
    RULE_SETS = tuple(sorted(tuple(RULES) + (NO_RULE,)))
    ORDER = ('diverged', 'contact') + tuple(RULES) + ('height_gap', 'controller_failure', 'timeout')


def register(cls: R) -> R:
    """Add rule ``cls`` (a decorator): looked for after the rules registered before it."""
    if not cls.name or cls.name in RULES or cls.name == NO_RULE:
        raise ValueError(f'stop rule {cls.name!r}: a name is needed, once')
    RULES[cls.name] = cls()
    _derive_names()
    return cls


@contextlib.contextmanager
def registered(cls: Type[StopRule]) -> Iterator[Type[StopRule]]:
    """Register ``cls`` for the duration of a ``with`` block (tests)."""
    register(cls)
    try:
        yield cls
    finally:
        RULES.pop(cls.name, None)
        _derive_names()


def rules_of(names: Iterable[Optional[str]]) -> List[StopRule]:
    """Return the registered rules among ``names`` (rule-set names; ``none`` and None name no rule)."""
    wanted = set(names)
    return [r for n, r in RULES.items() if n in wanted]


def detect(looking: Sequence[StopRule], probe: Probe) -> Iterator[Tuple[StopRule, str]]:
    """Yield ``(rule, detail)`` for each rule of ``looking`` whose event happens at ``probe``, in order."""
    for rule in looking:
        detail = rule.fire(probe)
        if detail is not None:
            yield rule, detail


def event_text(rule: StopRule, t: float, detail: str, before_fault: bool = False) -> str:
    """Return the text of ``rule``'s event at ``t`` (during the preparation: before the fault)."""
    when = 'before the fault at' if before_fault else 'at'
    return f'self_collision ({rule.words}) {when} {t:.3f} s: {detail}'


@register
class RobotMeshes(StopRule):
    """Two bodies of the simulated robot touch (MuJoCo contacts between collision meshes, SRDF pairs excluded)."""

    name, words, self_contacts = 'robot_meshes', 'robot meshes', True

    def fire(self, probe: Probe) -> Optional[str]:
        return probe.meshes()


class _Spheres(StopRule):
    """Two spheres of the controller's undamaged model overlap (``robot/spheres.py``)."""

    spheres, costly = True, True
    pair: ClassVar[int] = 0        # which pair of Probe.sphere_pairs()

    def fire(self, probe: Probe) -> Optional[str]:
        pair = probe.sphere_pairs()[self.pair]
        return None if pair is None else str(probe.spheres.describe(pair))


@register
class ModelSpheres(_Spheres):
    """Any two members' spheres overlap (inria_wbc's model collision check)."""

    name, words, every_pair, pair = 'model_spheres', 'model spheres', True, 0


@register
class ArmSpheres(_Spheres):
    """The left arm's and the right arm's spheres (each with its gripper) overlap."""

    name, words, pair = 'arm_spheres', 'arm spheres', 1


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
           active: Sequence[str], behavior: CellMap, rule: str) -> RuleOutcome:
    """Outcome under ``rule`` of an episode that ran past the self-collision events.

    ``end`` is the :class:`Event` that ended it (a fall, a forbidden contact, a failure or the timeout),
    ``first`` the first :class:`Event` of each self-collision rule seen before that, ``touches`` maps a hand to
    ``(step, (X, Z))`` of its first wall contact, ``active`` the hands of the task, ``behavior`` makes the
    cells of the points reached up to the stop.
    """
    stop = end
    ev = first.get(rule)
    if ev is not None and ev.key() < end.key():
        stop = ev
    reached = {h: p for h, (k, p) in touches.items() if h in active and k <= stop.step}
    return RuleOutcome(float(round(stop.time, 9)), stop.status, reached, behavior.cells(reached, active), stop.text)
