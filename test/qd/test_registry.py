"""The algorithm registry: a new baseline is one class and one registration, and everything derives from it."""

from dataclasses import dataclass
import json
import os
from typing import Optional

import pytest

from mtmb_ros import config as c
from mtmb_ros.experiment.evaluators import analytic_evaluator, analytic_family
from mtmb_ros.experiment.runner import Experiment, run_serial
from mtmb_ros.qd import ALGORITHMS, make_algorithm, registry
from mtmb_ros.qd.base import Algorithm, Proposal
from mtmb_ros.qd.space import make_tasks
from mtmb_ros.studies.comparison import stats as comparison


class RoundRobinSearch(Algorithm):
    """A baseline as a contributor writes one: uniform commands on the tasks in turn, ``stride`` apart."""

    name, title = 'roundrobin', 'Round-robin search'

    @dataclass
    class Params:
        """``algorithms.roundrobin``."""

        stride: int = registry.param(1, registry.int_at_least(1), 'an integer >= 1')

    def _propose(self) -> Optional[Proposal]:
        return (self.asked * self.p.stride) % len(self.tasks), self._random_genome(), 'random', ()


@pytest.fixture
def roundrobin():
    with registry.registered(RoundRobinSearch):     # the one registration line (a module would use @register)
        yield RoundRobinSearch


def test_a_registered_baseline_runs_on_the_analytic_family_with_its_parameters(roundrobin, tmp_path):
    cfg = c.load_config(overrides={
        'experiment': {'family': 'analytic', 'situations': 3, 'budget': 30, 'algorithm': 'roundrobin'},
        'algorithms': {'roundrobin': {'stride': 5}}})
    assert cfg.algorithm_params() == {'stride': 5}
    exp = Experiment(str(tmp_path), cfg)
    run_serial(exp, analytic_evaluator(analytic_family(cfg)))
    summary = exp.finish(plots=False)
    with open(os.path.join(tmp_path, 'evaluations.jsonl')) as f:
        tasks = [json.loads(line)['task'] for line in f]
    assert summary['evaluations'] == 30 and summary['algorithm'] == 'roundrobin'
    assert tasks == [i * 5 % len(exp.tasks) for i in range(30)]      # the tasks in turn, 5 apart
    assert summary['elites'] > 0


def test_validation_defaults_and_names_derive_from_the_class(roundrobin):
    assert c.algorithm_defaults()['roundrobin'] == {'stride': 1}
    assert comparison.NAMES['roundrobin'] == 'Round-robin search'
    with pytest.raises(ValueError, match=r'algorithms\.roundrobin\.stride: expected an integer >= 1, got 0'):
        c.load_config(overrides={'algorithms': {'roundrobin': {'stride': 0}}})
    with pytest.raises(ValueError, match=r"algorithms\.roundrobin: unknown parameters \['step'\]; known: \['stride'\]"):
        c.load_config(overrides={'algorithms': {'roundrobin': {'step': 2}}})
    alg = make_algorithm('roundrobin', make_tasks(2), 8, 0, 10.0)
    assert alg.p.stride == 1 and [alg.ask().task for _ in range(3)] == [0, 1, 2]


def test_outside_its_registration_the_baseline_is_unknown():
    with registry.registered(RoundRobinSearch):
        assert 'roundrobin' in ALGORITHMS
    assert 'roundrobin' not in ALGORITHMS and 'roundrobin' not in comparison.NAMES
    with pytest.raises(ValueError, match='unknown algorithm'):
        make_algorithm('roundrobin', make_tasks(2), 8, 0, 10.0)


def test_the_paper_algorithms_declare_their_defaults_once():
    assert c.algorithm_defaults() == {'mtmb': {'init_elites': 0}, 'random': {},
                                      'grid': {'mode': 'balanced', 'counts': {}}, 'taskwise': {'init_elites': 1}}
    assert {a: comparison.NAMES[a] for a in ALGORITHMS} == {
        'mtmb': 'MTMB-MAP-Elites', 'random': 'Random search', 'grid': 'Grid search', 'taskwise': 'Task-wise MAP-Elites'}
    with pytest.raises(ValueError, match='registered twice'):
        registry.register(type('Other', (RoundRobinSearch,), {'name': 'mtmb'}))
