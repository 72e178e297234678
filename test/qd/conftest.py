"""Helpers of the algorithm tests: run an algorithm on the analytic family, serially."""

import pytest

from mtmb_ros.qd import make_algorithm
from mtmb_ros.qd.analytic import AnalyticFamily
from mtmb_ros.qd.base import Outcome
from mtmb_ros.qd.space import make_tasks


def run_on_family(name, seed, situations=10, per_task=125, family_seed=1, params=None):
    tasks = make_tasks(situations)
    fam = AnalyticFamily(situations, family_seed)
    alg = make_algorithm(name, tasks, per_task * len(tasks), seed, 10.0, params)
    asks = []
    while True:
        a = alg.ask()
        if a is None:
            break
        t = tasks[a.task]
        f, cell, reached, status = fam.evaluate(t.situation, t.hands, a.genome)
        alg.tell(a, Outcome(f, cell, reached, status))
        asks.append(a)
    return alg, asks


@pytest.fixture
def run():
    return run_on_family
