"""Archive rules: new cell in, better fitness replaces, worse or equal stays out, no behaviour never enters."""

import numpy as np

from mtmb_ros.qd.archive import Archive, Elite, IMPROVED, MultiTaskArchive, NEW, NO_BEHAVIOUR, REJECTED


def elite(cell, fitness, g=0.5):
    return Elite((g,) * 4, (0.0, 1.0), fitness, cell)


def test_insertion_rules():
    a = Archive(f_max=10.0)
    assert a.insert(elite((1, 2), 5.0)) == NEW
    assert a.insert(elite((1, 2), 4.0)) == REJECTED
    assert a.insert(elite((1, 2), 5.0)) == REJECTED          # equal fitness keeps the first
    assert a.insert(elite((1, 2), 7.0, g=0.1)) == IMPROVED
    assert a.elites[(1, 2)].fitness == 7.0 and a.elites[(1, 2)].genome == (0.1,) * 4
    assert a.insert(elite(None, 10.0)) == NO_BEHAVIOUR
    assert len(a) == 1
    assert a.insert(elite((0, 3), 10.0)) == NEW
    assert [e.cell for e in a.solutions()] == [(0, 3)]
    assert a.qd_score() == 17.0


def test_cells_are_distinct_per_task_and_insertion_ordered():
    m = MultiTaskArchive(3, 10.0)
    m.insert(2, elite((0, 0, 1, 1), 10.0))
    m.insert(0, elite((0, 0), 3.0))
    m.insert(0, elite((0, 1), 10.0))
    assert m.nonempty() == [0, 2] and m.n_elites() == 3
    assert m.solutions_per_task().tolist() == [1, 0, 1]
    assert [e.cell for e in m[0].elites.values()] == [(0, 0), (0, 1)]


def test_random_elite_is_uniform_and_seeded():
    a = Archive(10.0)
    for i in range(4):
        a.insert(elite((i, 0), 1.0))
    draws = [a.random_elite(np.random.default_rng(7)).cell for _ in range(3)]
    assert len(set(draws)) == 1                               # same generator state, same draw
    rng = np.random.default_rng(0)
    counts = np.bincount([a.random_elite(rng).cell[0] for _ in range(4000)], minlength=4)
    assert counts.min() > 850                                 # ~1000 each


def test_elite_round_trips_through_dict():
    e = Elite((0.1, 0.2, 0.3, 0.4), (0.5, 1.0), 10.0, (2, 5), {'right': (0.51, 1.02)}, 12)
    assert Elite.from_dict(e.to_dict()) == e
