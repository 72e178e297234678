"""Shared, expensive objects of the scenario tests (one evaluator, situations prepared once)."""

import pytest

from mtmb_ros.config import load_config
from mtmb_ros.experiment.situations import sample_situation
from mtmb_ros.scenario.episode import Evaluator


@pytest.fixture(scope='session')
def evaluator():
    return Evaluator(load_config())


@pytest.fixture(scope='session')
def saved_situation(evaluator):
    """Situation 3 of seed 0: right leg amputated at the hip yaw; wall at 0.59 m, +0.45 rad.

    The right hand at (0.0, 1.0) on the wall saves it (found with a 5 x 5 grid of bench/fidelity.py's).
    """
    return sample_situation(3, 0, evaluator)


@pytest.fixture(scope='session')
def hopeless_situation(evaluator):
    """Situation 6 of seed 0: right leg amputated at the hip yaw; wall at 0.89 m, -0.86 rad (no saving contact)."""
    return sample_situation(6, 0, evaluator)
