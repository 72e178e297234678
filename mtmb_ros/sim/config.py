"""The physics parameters of the simulated Talos (the ``simulation`` section of config/default.yaml)."""

from dataclasses import dataclass, fields
from typing import Any, Mapping, Optional, Tuple

from mtmb_ros.params import from_mapping

#: MuJoCo's own friction solver settings: (noslip_iterations, cone, impratio).
SOFT_FRICTION = (0, 'pyramidal', 1.0)
#: When the friction settings apply: the whole episode, or from a hand's first wall touch on.
FRICTION_FROM = ('start', 'touch')


@dataclass
class SimConfig:
    """Physics parameters (documented in config/default.yaml)."""

    timestep: float = 0.002
    control_dt: float = 0.002
    actuation: str = 'position'        # 'position' servos (paper) or 'torque' (closed-loop option)
    kp: float = 5000.0
    kv: float = 50.0
    joint_damping: float = 0.0
    friction: Tuple[float, float, float] = (1.0, 0.005, 0.0001)
    solref: Tuple[float, float] = (0.02, 1.0)
    lock_solref: Tuple[float, float] = (0.004, 1.0)
    height_gap: float = 0.4
    self_contacts: bool = False            # robot bodies collide with each other (False: D-Reflex's DART)
    # MuJoCo's soft friction lets a loaded contact creep (a saved robot's hands slide down the wall): the noslip
    # pass or stiffer friction (impratio, elliptic cones) stop it. doc/fidelity.md, "Hard friction".
    noslip_iterations: int = 0
    cone: str = 'elliptic'
    impratio: float = 10.0
    # 'touch': MuJoCo's own friction (SOFT_FRICTION) until a hand first touches the wall in the episode, then
    # the three settings above; 'start': the settings above throughout, the pre-fault run included.
    friction_from: str = 'start'

    @classmethod
    def from_dict(cls, d: Optional[Mapping[str, Any]]) -> 'SimConfig':
        """Build from a mapping (a config section); unknown keys and bad values raise ``ValueError``."""
        cfg: SimConfig = from_mapping(cls, d, 'simulation')
        return cfg

    def validate(self) -> None:
        if not 0 < self.timestep <= 0.01:
            raise ValueError(f'physics timestep must be in (0, 0.01] s, got {self.timestep}')
        ratio = self.control_dt / self.timestep
        if self.control_dt <= 0 or abs(ratio - round(ratio)) > 1e-9 or round(ratio) < 1:
            raise ValueError('control_dt must be a whole multiple of the physics timestep')
        if self.actuation not in ('position', 'torque'):
            raise ValueError(f"actuation must be 'position' or 'torque', got {self.actuation!r}")
        if not (self.kp > 0 and self.kv >= 0 and self.height_gap > 0):
            raise ValueError('kp > 0, kv >= 0 and height_gap > 0 are required')
        if not isinstance(self.self_contacts, bool):
            raise ValueError(f'simulation.self_contacts must be true or false, got {self.self_contacts!r}')
        for name, ok in (('noslip_iterations', 0 <= self.noslip_iterations <= 1000), ('impratio', 1 <= self.impratio
                         <= 1000), ('cone', self.cone in ('pyramidal', 'elliptic')),
                         ('friction_from', self.friction_from in FRICTION_FROM)):
            if not ok:
                raise ValueError(f'simulation.{name} out of range: {getattr(self, name)!r} (config/default.yaml)')

    @property
    def substeps(self) -> int:
        return int(round(self.control_dt / self.timestep))

    @property
    def hard_friction(self) -> Tuple[int, str, float]:
        """Return the friction settings of the episode once they apply: (noslip_iterations, cone, impratio)."""
        return (self.noslip_iterations, self.cone, self.impratio)

    @property
    def switches_friction(self) -> bool:
        """Say whether the friction settings change at the first touch (``friction_from: touch``, not MuJoCo's)."""
        return self.friction_from == 'touch' and self.hard_friction != SOFT_FRICTION

    def key(self) -> Tuple[Any, ...]:
        return tuple(getattr(self, f.name) for f in fields(self))
