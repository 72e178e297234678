"""bench/episode_cost.py: its fixed episodes, its figures, and its export of a reference tree."""

import os

from bench_scripts import load
import pytest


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


def test_same_physics_sets_what_the_reference_lacks_and_refuses_what_it_cannot_run():
    b = _bench()
    neutral = {('simulation', 'cone'): 'pyramidal', ('simulation', 'friction_from'): 'start'}
    reference = {'timestep': 0.002, 'cone': 'pyramidal', 'impratio': 1.0}        # no friction_from yet
    today = {'timestep': 0.002, 'cone': 'elliptic', 'impratio': 10.0, 'friction_from': 'start'}
    assert b.same_physics(today, reference, neutral) == {'cone': 'elliptic', 'impratio': 10.0}
    assert b.same_physics(reference, reference, neutral) == {}
    with pytest.raises(ValueError, match="friction_from: 'touch'"):
        b.same_physics(dict(today, friction_from='touch'), reference, neutral)
    with pytest.raises(ValueError, match='noslip_iterations'):        # unknown to the reference, not neutral
        b.same_physics(dict(today, noslip_iterations=0), reference, neutral)


def test_reference_overrides_read_the_exported_tree_and_keep_the_explicit_ones_on_top(tmp_path):
    b = _bench()
    b.export('HEAD', str(tmp_path))
    import yaml
    sim = dict(b.raw_config()['simulation'], cone='pyramidal', impratio=1.0)   # MuJoCo's soft friction,
    del sim['friction_from']                                                   # from before friction_from
    with open(tmp_path / 'config' / 'default.yaml', 'w') as f:
        yaml.safe_dump({'simulation': sim}, f)
    today = {'simulation': {'impratio': 20.0}}
    out = b.reference_overrides(str(tmp_path), today, {'simulation': {'timestep': 0.001}}, True)
    assert out['simulation']['impratio'] == 20.0 and out['simulation']['timestep'] == 0.001
    assert out['simulation']['cone'] == b.raw_config()['simulation']['cone'] and len(out['simulation']) == 3
    assert b.reference_overrides(str(tmp_path), today, {'x': 1}, False) == {'x': 1}
