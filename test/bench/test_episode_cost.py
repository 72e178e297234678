"""bench/episode_cost.py: its fixed episodes, its figures, and its export of a reference tree."""

import os

from bench_scripts import load


def _bench():
    return load('episode_cost')


def test_episodes_are_seeded_and_alternate_hand_sets():
    from mtmb_ros.studies.speed.episodes import seeded_episodes
    a, c = seeded_episodes(6, 3, 0), seeded_episodes(6, 3, 0)
    assert a == c and [j['hands'] for j in a] == ['right', 'both'] * 3
    assert all(len(j['command']) == (2 if j['hands'] == 'right' else 4) for j in a)
    assert all(0 <= j['situation'] < 3 for j in a) and seeded_episodes(6, 3, 1) != a
    assert all(-0.75 <= x <= 0.75 and 0.25 <= z <= 1.75 for j in a for x, z in zip(j['command'][::2],
                                                                                   j['command'][1::2]))


def test_compare_counts_outcomes_and_costs():
    b = _bench()
    ref = [{'fitness': 10.0, 'status': 'timeout', 'cells': [1, 2], 'cpu': 2.0, 'steps': 3000},
           {'fitness': 5.0, 'status': 'fall', 'cells': None, 'cpu': 1.0, 'steps': 500}]
    new = [{'fitness': 10.0, 'status': 'timeout', 'cells': [1, 3], 'cpu': 1.0, 'steps': 3000},
           {'fitness': 5.5, 'status': 'forbidden_wall_contact', 'cells': None, 'cpu': 0.5, 'steps': 750}]
    out = b.compare(ref, new, 10.0)
    assert out['ratio'] == 2.0 and out['episodes_per_core_s'] == round(2 / 1.5, 3)
    assert out['outcome_same'] == 0.5 and out['saved_same'] == 1.0 and out['cells_same'] == 0.5
    assert out['fitness_mad'] == 0.25 and out['saved'] == out['saved_reference'] == 1


def test_export_writes_the_reference_package(tmp_path):
    b = _bench()
    full = b.export('HEAD', str(tmp_path))
    assert len(full) == 40
    assert os.path.exists(tmp_path / 'mtmb_ros' / 'scenario' / 'episode.py')
    assert os.path.exists(tmp_path / 'config' / 'default.yaml')
