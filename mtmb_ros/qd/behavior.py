"""The behaviour space: the commanded wall box, its cells and f_max, beside :class:`~.space.CommandSpace`.

A behaviour is the point each hand of a task reached on the wall (wall X, Z in m); its cell is the tuple of
``cell_size`` squares holding those points (``floor(X / cell_size), floor(Z / cell_size)`` per hand: 2
integers for a right-hand task, 4 for both hands). A hand that never touched the wall leaves the episode
without a behaviour (no cell). Every cell of the package is made here: the episode's result (through the
configuration, see ``Config.behavior``), its outcome under each rule set, the analytic family and the
renderer. The default box and cell size are those of :class:`~mtmb_ros.scenario.situation.ScenarioConfig`.
"""

from dataclasses import dataclass
import math
from typing import Mapping, Optional, Sequence, Tuple

from mtmb_ros.scenario.situation import ScenarioConfig

from .archive import Cell
from .space import CommandSpace

_DEFAULT = ScenarioConfig()


@dataclass(frozen=True)
class BehaviorSpace:
    """The command box (``x_range``, ``z_range``, m), the cell size (m) and f_max (s) of an experiment."""

    x_range: Tuple[float, float] = _DEFAULT.command_x
    z_range: Tuple[float, float] = _DEFAULT.command_z
    cell_size: float = _DEFAULT.cell_size
    f_max: float = _DEFAULT.max_time

    def __post_init__(self) -> None:
        if not (self.cell_size > 0 and math.isfinite(self.cell_size)):
            raise ValueError(f'the cell size must be finite and > 0, got {self.cell_size}')

    @classmethod
    def of(cls, sc: ScenarioConfig) -> 'BehaviorSpace':
        """Return the behaviour space of a scenario section (its command box, cell size and f_max)."""
        return cls((float(sc.command_x[0]), float(sc.command_x[1])),
                   (float(sc.command_z[0]), float(sc.command_z[1])), float(sc.cell_size), float(sc.max_time))

    def commands(self) -> CommandSpace:
        """Return the command space of the box (genomes to wall commands)."""
        return CommandSpace(self.x_range, self.z_range)

    def square(self, x: float, z: float) -> Tuple[int, int]:
        """Return the cell (i, j) of one wall point."""
        return int(math.floor(x / self.cell_size)), int(math.floor(z / self.cell_size))

    def centre(self, x: float, z: float) -> Tuple[float, float]:
        """Return the wall coordinates of the centre of the cell holding (x, z)."""
        i, j = self.square(x, z)
        return (i + 0.5) * self.cell_size, (j + 0.5) * self.cell_size

    def cells(self, reached: Mapping[str, Sequence[float]], hands: Sequence[str]) -> Optional[Cell]:
        """Return the cell of the points ``reached`` by ``hands`` (in order), or None if one of them is missing."""
        if not all(h in reached for h in hands):
            return None
        return tuple(int(math.floor(v / self.cell_size)) for h in hands for v in reached[h])

    def per_hand(self) -> int:
        """Return the number of cells covering the command box of one hand."""
        def n(lo: float, hi: float) -> int:
            return math.floor(hi / self.cell_size) - math.floor(lo / self.cell_size) + 1
        return n(*self.x_range) * n(*self.z_range)

    def n_cells(self) -> Mapping[str, int]:
        """Return the cells of the command box per hand set: ``right`` one hand's, ``both`` their square."""
        per_hand = self.per_hand()
        return {'right': per_hand, 'both': per_hand ** 2}
