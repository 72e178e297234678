"""The start_experiment validation boundary (no ROS): every malformed request is a ValueError naming its key."""

import json
import os

import pytest

from mtmb_ros.config import raw_config
from mtmb_ros.experiment import request as rq


@pytest.fixture
def root(tmp_path):
    r = tmp_path / 'results'
    r.mkdir()
    return str(r)


def plan(root, **fields):
    return rq.plan_start(fields, raw_config(), root, clock=lambda: 0.0)


def analytic(**exp):
    return json.dumps({'experiment': {'family': 'analytic', **exp}})


def test_a_new_experiment_gets_a_folder_inside_the_root(root, monkeypatch):
    monkeypatch.chdir(root)     # experiment.results_root (default: results) is relative to the working directory
    p = plan(root, algorithm='random', budget=10, seed=4, config_yaml=analytic())
    assert p.folder == os.path.join(root, 'results', 'random-s4-19700101-000000')
    assert not p.resume and p.cfg.experiment.budget == 10 and p.cfg.experiment.seed == 4


@pytest.mark.parametrize('fields,match', [
    ({'config_yaml': 'experiment: 5'}, 'config section experiment: expected a mapping, got 5'),
    ({'config_yaml': 'experiment: [1, 2]'}, 'config section experiment: expected a mapping'),
    ({'config_yaml': 'experiment: {results_root: null}'}, 'experiment.results_root: expected a string, got None'),
    ({'config_yaml': 'experiment: {results_root: 5}'}, 'experiment.results_root: expected a string'),
    ({'config_yaml': 'experiment: {results_root: [a]}'}, 'experiment.results_root: expected a string'),
    ({'config_yaml': 'experiment: {results_root: true}'}, 'experiment.results_root: expected a string'),
    ({'config_yaml': '[' * 3000}, 'config_yaml: nested too deeply|config_yaml: not valid YAML'),
    ({'config_yaml': 'experiment: {budget: .nan}'}, 'experiment.budget: expected an integer, got nan'),
    ({'config_yaml': 'experiment: {situations: 1000000}'}, 'experiment.situations: expected an integer in'),
    ({'config_yaml': 'algorithms: {grid: {counts: {right: 5}}}'}, 'algorithms.grid.counts'),
    ({'config_yaml': 'experiment: {algorithm: taskwise, budget: 3, situations: 4}'},
     'algorithms.taskwise: taskwise: a budget of 3 gives no evaluation'),
    ({'config_yaml': 'experiment: [1, 2'}, 'config_yaml: not valid YAML at line 1, column'),
    ({'config_yaml': '- 1'}, 'config_yaml: expected a mapping of config sections'),
    ({'budget': 10, 'config_yaml': 'experiment: {budget: 20}'},
     'budget: the request field says 10 and config_yaml experiment.budget says 20'),
    ({'budget': 2 ** 40}, 'experiment.budget: expected an integer in'),
    ({'seed': 2 ** 64 - 1}, 'experiment.seed'),
    ({'algorithm': 'cmaes'}, 'experiment.algorithm: unknown algorithm'),
    ({'results_dir': '/'}, 'outside the results root'),
    ({'results_dir': '..'}, 'outside the results root'),
    ({'results_dir': '../../etc'}, 'outside the results root'),
    ({'results_dir': '/etc'}, 'outside the results root'),
    ({'results_dir': '/root'}, 'outside the results root'),
    ({'results_dir': '/dev/null'}, 'outside the results root'),
    ({'config_yaml': 'experiment: {results_root: /tmp}'}, 'experiment.results_root: .* is outside the results root'),
    ({'config_yaml': 'experiment: {results_root: ../..}'}, 'experiment.results_root: .* is outside'),
])
def test_malformed_requests_name_the_problem(root, fields, match, monkeypatch):
    monkeypatch.chdir(root)
    with pytest.raises(ValueError, match=match):
        plan(root, **fields)


def test_resume_reads_the_folder_and_refuses_a_corrupt_or_foreign_one(root):
    first = plan(root, algorithm='random', budget=10, results_dir=os.path.join(root, 'run'), config_yaml=analytic(
        results_root=root))
    rq.create(first)
    assert sorted(os.listdir(first.folder)) == ['config.yaml', 'identity.json', 'plots']
    again = plan(root, results_dir=first.folder)
    assert again.resume and again.cfg.experiment.algorithm == 'random' and again.cfg.experiment.budget == 10
    with open(os.path.join(first.folder, 'config.yaml'), 'w') as f:
        f.write('- a list\n')
    with pytest.raises(ValueError, match='config.yaml: expected a mapping of config sections'):
        plan(root, results_dir=first.folder)
    with open(os.path.join(first.folder, 'config.yaml'), 'w') as f:
        f.write('experiment: {budget: [\n')
    with pytest.raises(ValueError, match='config.yaml: not valid YAML at line'):
        plan(root, results_dir=first.folder)
    os.makedirs(os.path.join(root, 'foreign'))
    with pytest.raises(ValueError, match='not an experiment folder of mtmb_ros'):
        plan(root, results_dir=os.path.join(root, 'foreign'))


def test_a_folder_written_before_preparation_resumes_that_experiment(root):
    # A kill during the preparation leaves the folder with its identity and config only: a resume with the
    # folder alone gets that experiment back, not the defaults.
    p = plan(root, algorithm='grid', budget=40, seed=7, situations=3, results_dir=os.path.join(root, 'k'),
             config_yaml=analytic(situation_seed=5, results_root=root))
    rq.create(p)
    r = plan(root, results_dir=p.folder)
    e = r.cfg.experiment
    assert r.resume and (e.algorithm, e.budget, e.seed, e.situations, e.situation_seed) == ('grid', 40, 7, 3, 5)


def test_resuming_with_other_settings_is_refused_before_any_work(root):
    # The folder's identity is checked by the boundary: a start that would fail after its preparation (the
    # optimizer answered success, then failed) is a refusal that names what differs.
    p = plan(root, algorithm='grid', budget=40, seed=7, situations=3, results_dir=os.path.join(root, 'k'),
             config_yaml=analytic(results_root=root))
    rq.create(p)
    with pytest.raises(ValueError, match=r'holds another experiment \(differs in budget, situations\)'):
        plan(root, results_dir=p.folder, budget=50, situations=4)
    assert plan(root, results_dir=p.folder, budget=40, situations=3).resume


def test_the_folder_appears_whole_or_not_at_all(root, monkeypatch):
    from mtmb_ros.experiment import results as res
    p = plan(root, algorithm='random', budget=5, results_dir=os.path.join(root, 'atomic'),
             config_yaml=analytic(results_root=root))

    def broken(path, obj, indent=None):
        raise OSError(28, 'No space left on device')
    monkeypatch.setattr(res, 'write_json', broken)
    with pytest.raises(ValueError, match='cannot create .*No space left'):
        rq.create(p)
    assert os.listdir(root) == []
