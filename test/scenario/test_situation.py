"""Situation sampling: reproducible, rejecting draws that touch the wall before the fault."""

import numpy as np
import pytest

from mtmb_ros.experiment.situations import sample_situation
from mtmb_ros.robot.faults import FaultSet
from mtmb_ros.scenario.situation import draw_situation, ScenarioConfig, Situation, situation_from_dict
from mtmb_ros.sim.scene import Wall


def test_drawing_is_reproducible_and_in_range():
    cfg = ScenarioConfig()
    a = draw_situation(np.random.default_rng(5), cfg)
    b = draw_situation(np.random.default_rng(5), cfg)
    assert a.describe() == b.describe()
    assert 0.4 <= a.wall.distance <= 1.0 and -1.0 <= a.wall.angle <= 1.0
    assert np.all(a.right_offset >= cfg.hand_offset_low) and np.all(a.right_offset <= cfg.hand_offset_high)
    assert len(a.faults.faults) >= 1


def test_sampled_situation_is_prepared_and_same_from_same_seed(evaluator, saved_situation):
    again = sample_situation(3, 0, evaluator)
    assert again.describe() == saved_situation.describe()
    snap, snap2 = saved_situation.snapshot, again.snapshot
    assert snap.robot.time == pytest.approx(4.0)
    assert np.array_equal(snap.robot.q, snap2.robot.q)
    assert np.array_equal(snap.controller['q'], snap2.controller['q'])


def test_a_draw_that_touches_the_wall_before_the_fault_is_rejected(evaluator):
    s = Situation(0, 0, np.zeros(3), np.zeros(3), Wall(0.42, 0.0), FaultSet.from_pairs([('leg_right_4_joint',
                                                                                       'passive')]))
    why = evaluator.prepare(s)
    assert why is not None and 'wall' in why
    assert s.snapshot is None


def test_situation_dict_round_trip_and_validation(saved_situation):
    d = saved_situation.describe()
    s = situation_from_dict(d)
    assert s.describe() == d
    bad = dict(d, right_offset=[0.0, float('nan'), 0.0])
    with pytest.raises(ValueError, match='finite'):
        situation_from_dict(bad)
    with pytest.raises(ValueError, match='unknown joint'):
        situation_from_dict(dict(d, faults=[['leg_right_9_joint', 'passive']]))
    with pytest.raises(ValueError, match='impossible wall'):
        situation_from_dict(dict(d, wall={'distance': 0.0, 'angle': 0.0}))
    with pytest.raises(ValueError, match='impossible wall'):
        situation_from_dict(dict(d, wall={'distance': 1e308, 'angle': 0.0}))      # finite, and no scene
    with pytest.raises(ValueError, match='malformed'):
        situation_from_dict({'wall': {}})
