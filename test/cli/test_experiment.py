"""``mtmb experiment``: following an experiment (the CLI side, with a stand-in graph session)."""

import io
import types

import pytest

from mtmb_interfaces.msg import ExperimentStatus
from mtmb_ros.cli import experiment
from mtmb_ros.cli.ros_tools import CliError


class FakeSession:
    """Just what ``follow`` uses of a Session: a node to subscribe with, and spinning."""

    def __init__(self):
        self.node = types.SimpleNamespace(create_subscription=lambda *a, **k: None)

    def spin_for(self, seconds):
        pass


def answering(statuses):
    """Return a call_service stand-in answering get_status with the given statuses in turn."""
    it = iter(statuses)
    return lambda *a, **k: types.SimpleNamespace(status=next(it))


def status(state, results_dir, message=''):
    return ExperimentStatus(state=state, results_dir=results_dir, message=message)


def args():
    return types.SimpleNamespace(namespace='/', timeout=5.0, out=io.StringIO())


def test_follow_refuses_the_status_of_another_optimizer(monkeypatch, tmp_path):
    # A second optimizer of the same name on the domain answers get_status for its own (idle) state.
    monkeypatch.setattr(experiment, 'call_service', answering([status(ExperimentStatus.STATE_IDLE, '')]))
    with pytest.raises(CliError, match=r'answers for no experiment \(idle\), not .*another optimizer'):
        experiment.follow(FakeSession(), args(), str(tmp_path / 'ours'))


def test_follow_ends_with_its_own_experiment(monkeypatch, tmp_path):
    ours = str(tmp_path / 'ours')
    monkeypatch.setattr(experiment, 'call_service', answering([
        status(ExperimentStatus.STATE_RUNNING, ours, 'preparing the situations'),
        status(ExperimentStatus.STATE_FAILED, ours, 'could not start: no worker')]))
    monkeypatch.setattr(experiment.time, 'monotonic', iter(range(0, 1000, 3)).__next__)
    a = args()
    assert experiment.follow(FakeSession(), a, ours) == 1
    assert 'failed: could not start: no worker' in a.out.getvalue()
