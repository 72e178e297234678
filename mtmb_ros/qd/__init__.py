"""Quality-diversity algorithms over a family of tasks (pure Python, no ROS): archives, variation, algorithms.

An algorithm is a class registered in :mod:`.registry` (``@register``); importing this package registers the
paper's four (:mod:`.mtmb`, :mod:`.baselines`).
"""

from typing import Any, Dict, Iterable, Optional, Type

from . import baselines, mtmb     # noqa: F401  (they register their algorithms)
from .base import Algorithm
from .registry import ALGORITHMS, get
from .space import Task
from .variation import VariationConfig

__all__ = ['ALGORITHMS', 'make_algorithm']


def make_algorithm(name: str, tasks: Iterable[Task], budget: int, seed: int, f_max: float,
                   params: Optional[Dict[str, Any]] = None,
                   variation: Optional[VariationConfig] = None) -> Algorithm:
    """Return the algorithm ``name`` (one of :data:`ALGORITHMS`); ``ValueError`` names the known ones."""
    cls: Type[Algorithm] = get(name)
    return cls(tasks, budget, seed, f_max, params, variation or VariationConfig())
