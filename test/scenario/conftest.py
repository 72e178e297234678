"""Shared, expensive objects of the scenario tests (one evaluator, situations prepared once)."""

import pytest

from mtmb_ros.scenario.episode import Evaluator
from mtmb_ros.scenario.situation import sample_situation


@pytest.fixture(scope='session')
def evaluator():
    return Evaluator()


@pytest.fixture(scope='session')
def saved_situation(evaluator):
    """Situation 2 of seed 0: passive hip yaw, locked hip roll and knee, passive ankle roll; wall at 0.42 m.

    The right hand at (0.75, 0.75) on the wall saves it (found with bench/fidelity.py).
    """
    return sample_situation(2, 0, evaluator)


@pytest.fixture(scope='session')
def hopeless_situation(evaluator):
    """Situation 3 of seed 0: right leg amputated at the hip yaw."""
    return sample_situation(3, 0, evaluator)
