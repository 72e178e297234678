"""MTMB-MAP-Elites as the paper defines it (section "Algorithm"), rule by rule.

- Initialisation: random commands on uniformly drawn tasks until the archives hold n elites (n: the number of
  tasks by default, or ``init_elites``); elites, not evaluations, are counted.
- Then each evaluation: two tasks drawn uniformly and independently among the tasks that hold elites, one
  uniform elite of each, their variation, evaluated on a task drawn uniformly among *all* tasks, and inserted
  in that task's archive.
- Insertion: a new cell is added, an occupied cell is replaced only by a strictly greater fitness, an
  evaluation without behaviour enters no archive.

The variation operator is replaced by a spy, so the tests see the genomes that were really crossed, not only
the ``parents`` an ask reports. Every draw is seeded: the counts below are the same on every run; the
tolerances are several standard deviations wide.
"""

import collections

import numpy as np
import pytest

from mtmb_ros.qd import make_algorithm
from mtmb_ros.qd import mtmb as mtmb_module
from mtmb_ros.qd.archive import Elite, IMPROVED, NEW, NO_BEHAVIOUR, REJECTED
from mtmb_ros.qd.base import Outcome
from mtmb_ros.qd.space import make_tasks

DRAWS = 6000


@pytest.fixture
def crossed(monkeypatch):
    """Replace MTMB's variation by a spy: record the two parent genomes, return a copy of the first."""
    calls = []

    def spy(x, y, cfg, rng):
        calls.append((tuple(float(v) for v in x), tuple(float(v) for v in y)))
        return np.array(x, dtype=float)

    monkeypatch.setattr(mtmb_module, 'vary', spy)
    return calls


def seeded_mtmb(n_tasks, elites_per_task, seed=0):
    """Return an MTMB run past its initialisation whose archives hold the given elites (task -> count).

    Every elite has a distinct genome, so a genome names its (task, cell).
    """
    tasks = make_tasks(n_tasks // 2)
    alg = make_algorithm('mtmb', tasks, 10 ** 6, seed, 10.0, {'init_elites': 1})
    owner = {}
    for task, count in elites_per_task.items():
        for c in range(count):
            genome = (task / 100.0, c / 100.0, 0.5, 0.5)
            assert alg.archive.insert(task, Elite(genome, (), 1.0, (c, 0))) == NEW
            owner[genome] = (task, (c, 0))
    return alg, owner


def ask_variations(alg, n):
    """Make n asks without telling (the archives stay as they are); each must be a variation."""
    asks = [alg.ask() for _ in range(n)]
    assert all(a.origin == 'variation' for a in asks)
    return asks


# -- the parents ---------------------------------------------------------------------------------------------
def test_parents_are_two_tasks_drawn_uniformly_and_independently_among_the_tasks_with_elites(crossed):
    # Tasks 1, 4 and 6 hold elites, in unequal numbers (1, 2 and 5): a task's chance must not depend on them.
    alg, owner = seeded_mtmb(8, {1: 1, 4: 2, 6: 5})
    asks = ask_variations(alg, DRAWS)
    assert len(crossed) == DRAWS
    pairs = [(owner[x][0], owner[y][0]) for x, y in crossed]
    assert [tuple(p[0] for p in a.parents) for a in asks] == pairs        # what the ask reports is what was crossed
    for side in (0, 1):
        counts = collections.Counter(p[side] for p in pairs)
        assert set(counts) == {1, 4, 6}
        assert all(abs(counts[t] / DRAWS - 1 / 3) < 0.03 for t in counts), counts
    # independent: the same task twice in 1/3 of the pairs, and each of the 9 ordered pairs in 1/9
    same = sum(a == b for a, b in pairs) / DRAWS
    assert abs(same - 1 / 3) < 0.03, same
    joint = collections.Counter(pairs)
    assert len(joint) == 9 and all(abs(v / DRAWS - 1 / 9) < 0.02 for v in joint.values()), joint


def test_each_parent_is_a_uniform_elite_of_its_task(crossed):
    alg, owner = seeded_mtmb(4, {0: 1, 3: 4})
    asks = ask_variations(alg, DRAWS)
    cells = collections.Counter()
    for a, (x, y) in zip(asks, crossed):
        for genome, (task, cell, _) in zip((x, y), a.parents):
            assert owner[genome] == (task, cell)
            if task == 3:
                cells[cell] += 1
    assert len(cells) == 4
    total = sum(cells.values())
    assert all(abs(v / total - 1 / 4) < 0.03 for v in cells.values()), cells
    # the two parents are drawn separately: from one task with 4 elites they are the same elite 1/4 of the time
    both3 = [(x, y) for a, (x, y) in zip(asks, crossed) if a.parents[0][0] == a.parents[1][0] == 3]
    assert abs(sum(x == y for x, y in both3) / len(both3) - 1 / 4) < 0.05


def test_the_child_is_evaluated_on_a_task_drawn_uniformly_among_all_tasks(crossed):
    # 10 tasks, only 2 hold elites: the 8 empty ones get the child as often as the others.
    alg, _ = seeded_mtmb(10, {2: 3, 7: 1})
    asks = ask_variations(alg, DRAWS)
    counts = collections.Counter(a.task for a in asks)
    assert set(counts) == set(range(10))
    assert all(abs(v / DRAWS - 1 / 10) < 0.02 for v in counts.values()), counts
    # and independently of the parents: a parent's task in 1/10 of the asks for each parent
    for side in (0, 1):
        on_parent = sum(a.task == a.parents[side][0] for a in asks) / DRAWS
        assert abs(on_parent - 1 / 10) < 0.02, on_parent


def test_the_child_goes_into_the_archive_of_the_task_it_was_evaluated_on(crossed):
    alg, _ = seeded_mtmb(6, {0: 2})
    for _ in range(50):
        a = alg.ask()
        before = [len(arch) for arch in alg.archive.archives]
        cell = (9, a.id)        # a cell no archive has
        assert alg.tell(a, Outcome(3.0, cell)) == NEW
        after = [len(arch) for arch in alg.archive.archives]
        assert [b - a_ for a_, b in zip(before, after)] == [int(t == a.task) for t in range(6)]
        assert alg.archive[a.task].elites[cell].genome == tuple(a.genome)


# -- initialisation ------------------------------------------------------------------------------------------
def _run_initialisation(tasks, params, hit_every, seed=1, asks=600):
    """Ask and tell; one evaluation in hit_every reaches a new cell. Return (origins, elites before each ask)."""
    alg = make_algorithm('mtmb', tasks, asks, seed, 10.0, params)
    origins, elites_before, init_tasks, init_genomes = [], [], [], []
    for i in range(asks):
        elites_before.append(alg.archive.n_elites())
        a = alg.ask()
        origins.append(a.origin)
        if a.origin == 'random':
            init_tasks.append(a.task)
            init_genomes.append(a.genome)
        alg.tell(a, Outcome(2.0, (i, 0) if i % hit_every == 0 else None))
    return alg, origins, elites_before, init_tasks, np.array(init_genomes)


@pytest.mark.parametrize('params,n', [({}, 12), ({'init_elites': 0}, 12), ({'init_elites': 5}, 5)])
def test_initialisation_uses_random_commands_until_the_archives_hold_n_elites(params, n, crossed):
    # One evaluation in 7 reaches the wall: n elites take 7 (n - 1) + 1 evaluations, not n.
    tasks = make_tasks(6)
    alg, origins, elites_before, _, _ = _run_initialisation(tasks, params, hit_every=7)
    first_variation = origins.index('variation')
    assert first_variation == 7 * (n - 1) + 1
    assert set(origins[:first_variation]) == {'random'} and set(origins[first_variation:]) == {'variation'}
    assert elites_before[first_variation - 1] == n - 1 and elites_before[first_variation] == n
    assert len(crossed) == len(origins) - first_variation      # no variation during the initialisation


def test_elites_not_evaluations_or_improvements_end_the_initialisation():
    # Every evaluation reaches cell (0, 0) of its task, each better than the last: 6 tasks give at most 6
    # elites, so an initialisation until 8 elites never ends, however many evaluations and improvements.
    tasks = make_tasks(3)
    alg = make_algorithm('mtmb', tasks, 300, 0, 10.0, {'init_elites': 8})
    statuses = collections.Counter()
    for i in range(300):
        a = alg.ask()
        assert a.origin == 'random', i
        statuses[alg.tell(a, Outcome(1.0 + i / 100.0, (0, 0)))] += 1
    assert alg.archive.n_elites() == 6 and statuses[NEW] == 6 and statuses[IMPROVED] == 294


def test_initialisation_draws_tasks_uniformly_and_uniform_genomes():
    tasks = make_tasks(5)
    # No evaluation has a behaviour: the whole budget is initialisation.
    _, origins, _, init_tasks, genomes = _run_initialisation(tasks, {}, hit_every=10 ** 9, asks=DRAWS)
    assert set(origins[1:]) == {'random'}
    counts = collections.Counter(init_tasks)
    assert set(counts) == set(range(10))
    assert all(abs(v / DRAWS - 1 / 10) < 0.02 for v in counts.values()), counts
    assert genomes.shape == (DRAWS, 4) and genomes.min() >= 0.0 and genomes.max() <= 1.0
    assert np.all(np.abs(genomes.mean(axis=0) - 0.5) < 0.02)
    assert np.all(np.abs(genomes.var(axis=0) - 1 / 12) < 0.01)             # uniform on [0, 1]
    assert len({tuple(g) for g in genomes}) == DRAWS


# -- insertion -----------------------------------------------------------------------------------------------
def test_insertion_through_tell_new_cell_strictly_better_and_no_behaviour():
    tasks = make_tasks(2)
    alg = make_algorithm('mtmb', tasks, 100, 0, 10.0)

    def tell(task, fitness, cell):
        a = alg.ask()
        a.task = task                 # evaluated on task (the rule tested here is the insertion)
        return alg.tell(a, Outcome(fitness, cell)), tuple(a.genome)

    assert tell(1, 5.0, (2, 3))[0] == NEW
    first = alg.archive[1].elites[(2, 3)]
    assert tell(1, 5.0, (2, 3))[0] == REJECTED                 # equal fitness: the first elite stays
    assert alg.archive[1].elites[(2, 3)] is first
    assert tell(1, 4.0, (2, 3))[0] == REJECTED
    assert alg.archive[1].elites[(2, 3)] is first
    status, genome = tell(1, 5.5, (2, 3))
    assert status == IMPROVED and alg.archive[1].elites[(2, 3)].genome == genome
    assert alg.archive[1].elites[(2, 3)].fitness == 5.5
    assert tell(1, 0.5, (4, 4))[0] == NEW                      # a new cell enters whatever its fitness
    assert tell(1, 10.0, None)[0] == NO_BEHAVIOUR              # no behaviour, even at f_max: no archive
    assert tell(0, 10.0, None)[0] == NO_BEHAVIOUR
    assert [len(a) for a in alg.archive.archives] == [0, 2, 0, 0]
    assert tell(0, 1.0, (2, 3))[0] == NEW                      # the same cell of another task is another cell
    assert [len(a) for a in alg.archive.archives] == [1, 2, 0, 0]
