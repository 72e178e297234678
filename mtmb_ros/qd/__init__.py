"""Quality-diversity algorithms over a family of tasks (pure Python, no ROS): archives, variation, algorithms."""

from .baselines import GridSearch, RandomSearch, TaskWiseMapElites
from .mtmb import MTMBMapElites

ALGORITHMS = {cls.name: cls for cls in (MTMBMapElites, RandomSearch, GridSearch, TaskWiseMapElites)}


def make_algorithm(name, tasks, budget, seed, f_max, params=None, variation=None):
    """Return the algorithm ``name`` (one of :data:`ALGORITHMS`); ``ValueError`` names the known ones."""
    if name not in ALGORITHMS:
        raise ValueError(f'unknown algorithm {name!r}; known: {", ".join(sorted(ALGORITHMS))}')
    from .variation import VariationConfig
    return ALGORITHMS[name](tasks, budget, seed, f_max, params, variation or VariationConfig())
