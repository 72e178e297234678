"""Faults of the right leg: passive (no torque), locked (held at its angle at fault time), amputated.

An amputated joint removes its child link and everything below it from the *simulated* robot, so nothing
can be damaged below an amputation. The controller never knows: it always uses the undamaged model.
The sampler follows D-Reflex: each of the six joints is damaged with p = 0.5, a damaged joint is amputated
with p = 0.25 (ending the chain), passive with 0.375, locked with 0.375; a draw with no damage is redrawn.
"""

from dataclasses import dataclass
from typing import Any, Iterable, List, Optional, Sequence, Set, Tuple

import numpy as np

from .model import RIGHT_LEG_JOINTS

PASSIVE = 'passive'
LOCKED = 'locked'
AMPUTATED = 'amputated'
KINDS = (PASSIVE, LOCKED, AMPUTATED)


@dataclass(frozen=True)
class Fault:
    """One damaged joint."""

    joint: str
    kind: str


@dataclass(frozen=True)
class FaultSet:
    """A valid combination of faults, in chain order (hip to ankle); hashable, so it keys the model cache."""

    faults: Tuple[Fault, ...] = ()

    def __post_init__(self) -> None:
        seen = set()
        order = {j: i for i, j in enumerate(RIGHT_LEG_JOINTS)}
        for f in self.faults:
            if not isinstance(f, Fault):
                raise ValueError(f'not a Fault: {f!r}')
            if f.joint not in order:
                raise ValueError(f'unknown joint {f.joint!r} in a fault; faults apply to {list(RIGHT_LEG_JOINTS)}')
            if f.kind not in KINDS:
                raise ValueError(f'unknown fault kind {f.kind!r}; choose one of {list(KINDS)}')
            if f.joint in seen:
                raise ValueError(f'joint {f.joint} is damaged twice')
            seen.add(f.joint)
        ordered = tuple(sorted(self.faults, key=lambda f: order[f.joint]))
        object.__setattr__(self, 'faults', ordered)
        amp = [f for f in ordered if f.kind == AMPUTATED]
        if amp and ordered[-1] is not amp[0]:
            raise ValueError(f'nothing can be damaged below the amputated {amp[0].joint}')

    @classmethod
    def from_pairs(cls, pairs: Iterable[Sequence[str]]) -> 'FaultSet':
        """Build from ``[(joint, kind), ...]``."""
        return cls(tuple(Fault(str(j), str(k)) for j, k in pairs))

    def of_kind(self, kind: str) -> Tuple[str, ...]:
        """Return the joints damaged with ``kind``, in chain order."""
        return tuple(f.joint for f in self.faults if f.kind == kind)

    @property
    def amputated(self) -> Optional[str]:
        """Return the amputated joint, or None."""
        a = self.of_kind(AMPUTATED)
        return a[0] if a else None

    def __str__(self) -> str:
        return ', '.join(f'{f.joint.replace("_joint", "")} {f.kind}' for f in self.faults) or 'none'


def sample_faults(rng: np.random.Generator, p_damage: float = 0.5, p_amputated: float = 0.25,
                  p_passive: float = 0.375, p_locked: float = 0.375) -> FaultSet:
    """Draw a non-empty :class:`FaultSet` with D-Reflex's distribution."""
    probs = np.array([p_amputated, p_passive, p_locked], dtype=float)
    if not (0 < p_damage <= 1) or np.any(probs < 0) or not np.isclose(probs.sum(), 1.0):
        raise ValueError('fault probabilities: 0 < p_damage <= 1 and the three kinds must sum to 1')
    kinds = (AMPUTATED, PASSIVE, LOCKED)
    while True:
        faults: List[Fault] = []
        for joint in RIGHT_LEG_JOINTS:
            if rng.random() < p_damage:
                kind = kinds[rng.choice(3, p=probs)]
                faults.append(Fault(joint, kind))
                if kind == AMPUTATED:
                    break
        if faults:
            return FaultSet(tuple(faults))


def child_link(joint: str) -> str:
    """URDF child link of a leg joint (``leg_right_4_joint`` -> ``leg_right_4_link``)."""
    return joint.replace('_joint', '_link')


def apply_to_spec(spec: Any, faults: FaultSet, lock_solref: Sequence[float] = (0.004, 1.0)) -> Set[str]:
    """Damage a Talos ``MjSpec`` in place: amputate, zero passive/locked actuators, add lock equalities.

    Locked joints get a joint equality whose target angle (``eq_data[0]``) is set at fault time, and their
    servo is switched off so that it does not fight the lock.
    """
    import mujoco
    amp = faults.amputated
    removed_joints: Set[str] = set()
    if amp is not None:
        body = spec.body(child_link(amp))
        stack = [body]
        while stack:
            b = stack.pop()
            removed_joints.update(j.name for j in b.joints)
            stack.extend(b.bodies)
        removed_bodies: Set[str] = set()
        stack = [body]
        while stack:
            b = stack.pop()
            removed_bodies.add(b.name)
            stack.extend(b.bodies)
        for a in list(spec.actuators):
            if a.target in removed_joints:
                spec.delete(a)
        for e in list(spec.excludes):
            if e.bodyname1 in removed_bodies or e.bodyname2 in removed_bodies:
                spec.delete(e)
        spec.delete(body)
    for joint in faults.of_kind(PASSIVE) + faults.of_kind(LOCKED):
        a = spec.actuator(joint)
        a.gainprm = np.zeros_like(np.asarray(a.gainprm))
        a.biasprm = np.zeros_like(np.asarray(a.biasprm))
    for joint in faults.of_kind(LOCKED):
        spec.add_equality(name=f'lock_{joint}', type=mujoco.mjtEq.mjEQ_JOINT, name1=joint,
                          solref=list(lock_solref), active=True)
    return removed_joints
