"""An episode's result under one rule set of an all-rules episode, and its JSON form."""

import pytest

from mtmb_ros.scenario.result import EpisodeResult, RuleOutcome


def all_rules_result():
    outcomes = {'none': RuleOutcome(10.0, 'timeout', {'right': (0.1, 1.0)}, (0, 5), 'timeout at 10.000 s'),
                'arm_spheres': RuleOutcome(4.5, 'self_collision', {}, None, 'self_collision (arm spheres) at 4.5')}
    return EpisodeResult(1, 'right', (0.1, 1.0), 10.0, 'timeout', {'right': (0.1, 1.0)}, (0, 5),
                         ['right hand on the wall', 'self_collision (arm spheres) at 4.5'], 0.3, outcomes, episode=4)


def test_for_rule_is_the_result_that_rule_sets_episode_returns():
    r = all_rules_result()
    arms = r.for_rule('arm_spheres')
    assert (arms.fitness, arms.status, arms.reached, arms.cells, arms.events) == \
           (4.5, 'self_collision', {}, None, ['self_collision (arm spheres) at 4.5'])
    assert (arms.situation_id, arms.hands, arms.command, arms.wall_time, arms.episode, arms.outcomes) == \
           (1, 'right', (0.1, 1.0), 0.3, 4, None)
    assert r.for_rule('none').cells == (0, 5) and r.outcomes is not None      # the all-rules result is untouched
    with pytest.raises(KeyError, match='robot_meshes'):
        r.for_rule('robot_meshes')
    with pytest.raises(KeyError):
        arms.for_rule('none')


def test_to_dict_writes_the_outcomes_as_json_data():
    d = all_rules_result().to_dict()
    assert d['outcomes']['none'] == {'fitness': 10.0, 'status': 'timeout', 'reached': {'right': [0.1, 1.0]},
                                     'cells': [0, 5], 'event': 'timeout at 10.000 s'}
    assert d['outcomes']['arm_spheres']['cells'] is None and d['cells'] == [0, 5]
