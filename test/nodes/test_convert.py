"""Message <-> core conversions."""

import numpy as np
import pytest

from builtin_interfaces.msg import Time
from mtmb_interfaces.msg import Fault

from mtmb_ros.nodes import convert
from mtmb_ros.robot.faults import FaultSet
from mtmb_ros.scenario.episode import EpisodeResult, Observation, Output
from mtmb_ros.scenario.situation import ScenarioConfig, Situation
from mtmb_ros.sim.scene import Wall
from mtmb_ros.sim.simulator import RobotState


def test_time_rounding_never_gives_a_full_second_of_nanoseconds():
    assert convert.set_time(Time(), 3.9999999999) == Time(sec=4, nanosec=0)
    assert convert.set_time(Time(), 4.002) == Time(sec=4, nanosec=2_000_000)


def test_situation_round_trip():
    s = Situation(3, 7, np.array([0.1, -0.2, 0.3]), np.array([0.0, 0.1, -0.1]), Wall(0.6, -0.4),
                  FaultSet.from_pairs([('leg_right_2_joint', 'locked'), ('leg_right_4_joint', 'amputated')]))
    back = convert.situation_from_msg(convert.situation_to_msg(s), ScenarioConfig())
    assert back.describe() == s.describe()


def test_bad_fault_kind_and_hands_raise_value_error():
    m = convert.situation_to_msg(Situation(0, 0, np.zeros(3), np.zeros(3), Wall(0.6, 0.0), FaultSet()))
    m.faults = [Fault(joint='leg_right_4_joint', kind=9)]
    with pytest.raises(ValueError, match='unknown kind'):
        convert.situation_from_msg(m, ScenarioConfig())
    with pytest.raises(ValueError, match='hands'):
        convert.hands_from_msg(5)


def test_lockstep_messages_round_trip_exactly():
    st = RobotState(4.5, np.array([0, 0, 1.0, 1, 0, 0, 0]), np.arange(6.0), np.array([0.1, np.nan]),
                    np.array([0.2, np.nan]))
    obs = convert.observation_from_msg(convert.observation_to_msg(Observation(5, True, False, st), 1, 4.01))
    assert (obs.step, obs.touch_right, obs.touch_left) == (5, True, False)
    assert np.array_equal(obs.state.q, st.q, equal_nan=True) and np.array_equal(obs.state.base_qvel, st.base_qvel)
    assert convert.observation_from_msg(convert.observation_to_msg(Observation(1, False, True), 1, 4.0)).state is None
    out = Output(5, True, np.array([0.1, 1 / 3]), 1.4, 1.0)
    back = convert.output_from_msg(convert.output_to_msg(out, 1, 2))
    assert back.step == 5 and back.ok and np.array_equal(back.command, out.command)
    assert (back.head_height, back.base_height) == (1.4, 1.0)


def test_result_to_msg_uses_wall_coordinates():
    r = EpisodeResult(2, 'both', (0.1, 1.0, 0.2, 1.1), 10.0, 'timeout', {'right': (0.12, 0.95)}, None, ['e'])
    m = convert.result_to_msg(r, 9)
    assert m.episode == 9 and m.hands == 1 and m.right_reached and not m.left_reached
    assert (m.right_contact.x, m.right_contact.y, m.right_contact.z) == (0.12, 0.0, 0.95)
    assert list(m.cells) == []
