"""The algorithms: budgets, grids, task order, initialisation, determinism, and MTMB against random search."""

import collections

import numpy as np
import pytest

from mtmb_ros.qd import ALGORITHMS, make_algorithm
from mtmb_ros.qd.analytic import AnalyticFamily, run_on_family as run_on_family_loop
from mtmb_ros.qd.base import Outcome
from mtmb_ros.qd.baselines import balanced_counts, grid_points
from mtmb_ros.qd.metrics import summarize
from mtmb_ros.qd.space import CommandSpace, make_tasks


def run_on_family(name, seed, situations=10, per_task=125, family_seed=1, params=None):
    tasks = make_tasks(situations)
    fam = AnalyticFamily(situations, family_seed)
    alg = make_algorithm(name, tasks, per_task * len(tasks), seed, 10.0, params)
    return alg, run_on_family_loop(alg, fam, tasks)


@pytest.fixture
def run():
    """Give the tests :func:`run_on_family`."""
    return run_on_family


def test_tasks_and_command_space():
    tasks = make_tasks(3)
    assert [(t.situation, t.hands) for t in tasks[:3]] == [(0, 'right'), (0, 'both'), (1, 'right')]
    space = CommandSpace((-0.75, 0.75), (0.25, 1.75))
    assert space.command([0, 1, 0.5, 0.5], tasks[0]) == (-0.75, 1.75)      # right hand reads 2 genes
    assert space.command([1, 0, 0.5, 0.5], tasks[1]) == (0.75, 0.25, 0.0, 1.0)
    assert np.allclose(space.genome((0.0, 1.0)), [0.5, 0.5])
    with pytest.raises(ValueError):
        make_tasks(0)
    with pytest.raises(ValueError):
        make_tasks(2, ['left'])


@pytest.mark.parametrize('name', sorted(ALGORITHMS))
def test_budget_is_exact_and_runs_are_reproducible(name, run):
    alg, asks = run(name, seed=3, situations=4, per_task=20)
    assert alg.asked == alg.told == len(asks) == alg.budget <= 4 * 2 * 20
    assert alg.ask() is None
    alg2, asks2 = run(name, seed=3, situations=4, per_task=20)
    assert [(a.task, a.genome.tolist()) for a in asks] == [(a.task, a.genome.tolist()) for a in asks2]
    _, asks3 = run(name, seed=4, situations=4, per_task=20)
    assert [a.genome.tolist() for a in asks] != [a.genome.tolist() for a in asks3]


def test_random_and_mtmb_budgets_are_the_whole_budget(run):
    for name in ('random', 'mtmb'):
        alg, asks = run(name, seed=0, situations=3, per_task=17)
        assert len(asks) == 3 * 2 * 17


def test_balanced_grid_counts():
    assert balanced_counts(125, 2) == (11, 11)
    assert balanced_counts(125, 4) == (3, 3, 3, 4)
    assert balanced_counts(1, 4) == (1, 1, 1, 1)
    assert balanced_counts(132, 2) == (11, 12)
    assert np.allclose(grid_points((2,)).ravel(), [0.25, 0.75])


@pytest.mark.parametrize('params,right,both', [({}, 121, 108), ({'mode': 'paper'}, 25, 100),
                                               ({'counts': {'right': [3, 4]}}, 12, 108)])
def test_grid_evaluations_per_task(params, right, both, run):
    alg, asks = run('grid', seed=0, situations=5, per_task=125, params=params)
    per_task = collections.Counter(a.task for a in asks)
    tasks = make_tasks(5)
    assert all(per_task[t.index] == (right if t.hands == 'right' else both) for t in tasks)
    assert alg.budget == 5 * (right + both)
    # the same commands on every task of a hand set
    genomes = collections.defaultdict(set)
    for a in asks:
        genomes[a.task].add(tuple(np.round(a.genome, 12)))
    assert genomes[0] == genomes[2] and genomes[1] == genomes[3]


def test_grid_and_taskwise_take_tasks_one_by_one_in_a_random_order(run):
    for name in ('grid', 'taskwise'):
        _, asks = run(name, seed=5, situations=6, per_task=10)
        order = [a.task for a in asks]
        blocks = [t for i, t in enumerate(order) if i == 0 or order[i - 1] != t]
        assert sorted(blocks) == list(range(12))               # each task is one contiguous block
        assert blocks != list(range(12))                       # in a shuffled order


def test_taskwise_gives_each_task_its_share_and_varies_its_own_elites(run):
    alg, asks = run('taskwise', seed=1, situations=4, per_task=30)
    assert set(collections.Counter(a.task for a in asks).values()) == {30}
    for a in asks:
        assert all(p[0] == a.task for p in a.parents)
    assert any(a.origin == 'variation' for a in asks)


def test_mtmb_initialises_until_n_elites_then_varies_elites_of_tasks_with_elites():
    tasks = make_tasks(5)
    alg = make_algorithm('mtmb', tasks, 400, 0, 10.0)
    rng = np.random.default_rng(0)
    origins = []
    for _ in range(400):
        a = alg.ask()
        if a.origin == 'variation':
            assert alg.archive.n_elites() >= len(tasks)
            assert all(len(alg.archive[p[0]]) for p in a.parents)
        else:
            assert alg.archive.n_elites() < len(tasks)
        origins.append(a.origin)
        hit = rng.random() < 0.5      # half the evaluations touch the wall somewhere
        alg.tell(a, Outcome(5.0, (int(rng.integers(8)), int(rng.integers(8))) if hit else None))
    first_var = origins.index('variation')
    assert first_var >= len(tasks) and set(origins[first_var:]) == {'variation'}


def test_bad_algorithm_arguments():
    tasks = make_tasks(2)
    with pytest.raises(ValueError, match='unknown algorithm'):
        make_algorithm('cmaes', tasks, 10, 0, 10.0)
    with pytest.raises(ValueError, match='budget'):
        make_algorithm('mtmb', tasks, 0, 0, 10.0)
    with pytest.raises(ValueError, match='no evaluation'):
        make_algorithm('taskwise', tasks, 3, 0, 10.0)
    with pytest.raises(ValueError, match='mode'):
        make_algorithm('grid', tasks, 100, 0, 10.0, {'mode': 'diagonal'})


def test_mtmb_finds_more_solutions_per_solved_task_than_random_search(run):
    """The paper's claim, on the analytic family, over 10 seeded replications of 20 tasks x 125 evaluations."""
    got = {}
    for name in ('mtmb', 'random'):
        got[name] = [summarize(run(name, seed=s, situations=10)[0].archive)['solutions_per_solved_task']
                     for s in range(10)]
    mtmb, rand = np.array(got['mtmb']), np.array(got['random'])
    assert np.median(mtmb) > np.median(rand)
    assert (mtmb > rand).sum() >= 8, (mtmb, rand)
