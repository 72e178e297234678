"""In-process evaluators for :func:`mtmb_ros.experiment.runner.run_serial`: the analytic family's.

An evaluator is ``evaluate(task, command, genome) -> EpisodeResult`` (:data:`Evaluate`): the in-process
``Evaluator.evaluate`` on a situation, or the analytic family's :meth:`~mtmb_ros.qd.analytic.AnalyticFamily.result`.
"""

import time
from typing import Callable, Sequence, TYPE_CHECKING

import numpy as np

from mtmb_ros.qd.space import Task
from mtmb_ros.scenario.result import EpisodeResult

if TYPE_CHECKING:
    from mtmb_ros.config import Config
    from mtmb_ros.qd.analytic import AnalyticFamily

Evaluate = Callable[[Task, Sequence[float], np.ndarray], EpisodeResult]     # evaluate(task, command, genome)


def analytic_evaluator(family: 'AnalyticFamily') -> Evaluate:
    """Return an ``evaluate`` over an :class:`~mtmb_ros.qd.analytic.AnalyticFamily`."""
    def evaluate(task: Task, command: Sequence[float], genome: np.ndarray) -> EpisodeResult:
        t0 = time.perf_counter()
        result = family.result(task.situation, task.hands, command, genome)
        result.wall_time = time.perf_counter() - t0
        return result
    return evaluate


def analytic_family(cfg: 'Config') -> 'AnalyticFamily':
    """Return the analytic family of a configuration (its situations, the scenario's behaviour space)."""
    from mtmb_ros.qd.analytic import AnalyticFamily
    e = cfg.experiment
    return AnalyticFamily(e.situations, e.situation_seed, cfg.analytic, cfg.behavior)
