"""Quality-diversity algorithms over a family of tasks (pure Python, no ROS): archives, variation, algorithms."""

from typing import Any, Dict, Iterable, Optional, Tuple, Type

from .base import Algorithm
from .baselines import GridSearch, RandomSearch, TaskWiseMapElites
from .mtmb import MTMBMapElites
from .space import Task
from .variation import VariationConfig

_CLASSES: Tuple[Type[Algorithm], ...] = (MTMBMapElites, RandomSearch, GridSearch, TaskWiseMapElites)
ALGORITHMS: Dict[str, Type[Algorithm]] = {cls.name: cls for cls in _CLASSES}


def make_algorithm(name: str, tasks: Iterable[Task], budget: int, seed: int, f_max: float,
                   params: Optional[Dict[str, Any]] = None,
                   variation: Optional[VariationConfig] = None) -> Algorithm:
    """Return the algorithm ``name`` (one of :data:`ALGORITHMS`); ``ValueError`` names the known ones."""
    if name not in ALGORITHMS:
        raise ValueError(f'unknown algorithm {name!r}; known: {", ".join(sorted(ALGORITHMS))}')
    return ALGORITHMS[name](tasks, budget, seed, f_max, params, variation or VariationConfig())
