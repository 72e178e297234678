"""Message <-> core conversions."""

from builtin_interfaces.msg import Time
import numpy as np
import pytest

from mtmb_interfaces.msg import ControllerCommand, Fault

from mtmb_ros.nodes import convert
from mtmb_ros.robot.faults import FaultSet
from mtmb_ros.scenario.lockstep import Observation, Output
from mtmb_ros.scenario.result import EpisodeResult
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
    outs = [Output(5, True, np.array([0.1, 1 / 3]), 1.4, 1.0, 2), Output(6, True, np.array([0.2, 2 / 3]), 1.3, 0.9, 3)]
    back = convert.outputs_from_msg(convert.outputs_to_msg(outs, 1))
    assert [o.step for o in back] == [5, 6] and all(o.ok for o in back)
    for o, b in zip(outs, back):
        assert np.array_equal(b.command, o.command)
        assert (b.head_height, b.base_height, b.relaxed_steps) == (o.head_height, o.base_height, o.relaxed_steps)


def test_a_failed_last_period_round_trips_and_ready_has_no_outputs():
    outs = [Output(5, True, np.array([0.1, 0.2]), 1.4, 1.0), Output(6, False, None, 1.3, 0.9)]
    back = convert.outputs_from_msg(convert.outputs_to_msg(outs, 1))
    assert back[0].ok and np.array_equal(back[0].command, outs[0].command)
    assert not back[1].ok and back[1].command is None and back[1].step == 6
    ready = ControllerCommand(episode=1, step=ControllerCommand.STEP_READY, ok=True)
    assert convert.outputs_from_msg(ready) == []


def test_a_malformed_controller_command_raises_value_error():
    bad = ControllerCommand(episode=1, step=3, periods=2, ok=True, command=[0.1] * 3, head_height=[1.0, 1.0],
                            base_height=[1.0, 1.0], relaxed_steps=[0, 0])
    with pytest.raises(ValueError, match='malformed'):
        convert.outputs_from_msg(bad)
    bad.command, bad.head_height = [0.1] * 4, [1.0]
    with pytest.raises(ValueError, match='malformed'):
        convert.outputs_from_msg(bad)


def test_result_to_msg_uses_wall_coordinates():
    r = EpisodeResult(2, 'both', (0.1, 1.0, 0.2, 1.1), 10.0, 'timeout', {'right': (0.12, 0.95)}, None, ['e'])
    m = convert.result_to_msg(r, 9)
    assert m.episode == 9 and m.hands == 1 and m.right_reached and not m.left_reached
    assert (m.right_contact.x, m.right_contact.y, m.right_contact.z) == (0.12, 0.0, 0.95)
    assert list(m.cells) == []


def test_a_result_round_trips_through_its_message_exactly():
    r = EpisodeResult(3, 'both', (0.1, 1.0, -0.2, 1.1), 7.123456789, 'fall', {'right': (0.1234567891234, 0.95),
                      'left': (-0.21, 1.3)}, (0, 4, -2, 6), ['e1', 'e2'], 0.25, episode=11)
    assert convert.result_from_msg(convert.result_to_msg(r, 11)) == r
    none = EpisodeResult(0, 'right', (0.0, 1.0), 4.5, 'fall', {}, None, [], 0.0, episode=2)
    assert convert.result_from_msg(convert.result_to_msg(none, 2)) == none
