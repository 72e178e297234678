"""mtmb_interfaces: every message and service imports, constructs, and round-trips (CDR and YAML)."""

import pytest
from rclpy.serialization import deserialize_message, serialize_message

from mtmb_interfaces import msg, srv
from mtmb_ros import msg_yaml
from mtmb_ros.cli.interface import all_interfaces, show_lines
from mtmb_ros.scenario import result

MESSAGES = ['Fault', 'Wall', 'Situation', 'ContactTargets', 'EpisodeResult', 'ExperimentProgress', 'ExperimentStatus',
            'EpisodeStart', 'SimStep', 'ControllerCommand']
SERVICES = ['ResetScenario', 'RunEpisode', 'StartExperiment', 'StopExperiment', 'GetStatus', 'SelectContact']


def sample_situation():
    s = msg.Situation(id=7, seed=2 ** 40, fault_time=1.5)
    s.right_hand_offset.x, s.left_hand_offset.z = 0.1, -0.2
    s.wall = msg.Wall(distance=0.8, angle=0.3)
    s.wall.pose.position.x = 0.85
    s.faults = [msg.Fault(joint='leg_left_4_joint', kind=msg.Fault.LOCKED),
                msg.Fault(joint='arm_left_1_joint', kind=msg.Fault.AMPUTATED)]
    return s


def samples():
    """Return {name: a filled instance} for every message and service request/response."""
    result = msg.EpisodeResult(situation_id=7, hands=msg.ContactTargets.HANDS_BOTH, command=[0.1, 1.0, -0.2, 1.1],
                               fitness=-0.25, status=msg.EpisodeResult.STATUS_FALL, right_reached=True,
                               cells=[3, 4], events=['fault at 1.5 s', 'right hand contact'], wall_time=2.5)
    result.right_contact.y = 0.4
    progress = msg.ExperimentProgress(experiment_id='e1', algorithm='mtmb', evaluations=10, budget=100, tasks=5,
                                      tasks_solved=2, tasks_solved_pct=40.0, solutions_per_solved_task=3.5,
                                      evaluations_per_second=12.0)
    status = msg.ExperimentStatus(state=msg.ExperimentStatus.STATE_RUNNING, message='ok', results_dir='/r',
                                  progress=progress)
    targets = msg.ContactTargets(hands=msg.ContactTargets.HANDS_RIGHT, command=[0.2, 1.1])
    targets.stamp.sec, targets.right.z = 3, 1.1
    return {
        'Fault': msg.Fault(joint='j', kind=msg.Fault.PASSIVE),
        'Wall': msg.Wall(distance=1.0, angle=-0.5),
        'Situation': sample_situation(),
        'ContactTargets': targets,
        'EpisodeResult': result,
        'ExperimentProgress': progress,
        'ExperimentStatus': status,
        'EpisodeStart': msg.EpisodeStart(episode=3, situation=sample_situation(), hands=1,
                                         command=[0.1, 1.0, 0.2, 1.1]),
        'SimStep': msg.SimStep(episode=3, step=7, touch_right=True, base_qpos=[0, 0, 1, 1, 0, 0, 0],
                               base_qvel=[0.0] * 6, q=[0.1, float('inf')], v=[0.0, 0.5]),
        'ControllerCommand': msg.ControllerCommand(episode=3, step=5, periods=2, ok=True, command=[0.1] * 64,
                                                   head_height=[1.5, 1.4], base_height=[1.0, 0.9],
                                                   relaxed_steps=[0, 1]),
        'ResetScenario.Request': srv.ResetScenario.Request(situation=sample_situation(), hands=1),
        'ResetScenario.Response': srv.ResetScenario.Response(success=True, message='m'),
        'RunEpisode.Request': srv.RunEpisode.Request(situation=sample_situation(), hands=0, command=[0.1, 0.2],
                                                     max_time=4.0),
        'RunEpisode.Response': srv.RunEpisode.Response(success=True, episode=12),
        'StartExperiment.Request': srv.StartExperiment.Request(algorithm='mtmb', budget=1000, situations=10,
                                                               seed=3, config_yaml='a: 1', results_dir='/tmp/r'),
        'StartExperiment.Response': srv.StartExperiment.Response(success=True, experiment_id='e1'),
        'StopExperiment.Request': srv.StopExperiment.Request(),
        'StopExperiment.Response': srv.StopExperiment.Response(success=False, message='idle'),
        'GetStatus.Request': srv.GetStatus.Request(),
        'GetStatus.Response': srv.GetStatus.Response(status=status),
        'SelectContact.Request': srv.SelectContact.Request(posture_q=[0.1, -0.2], base_pose=[0, 0, 1, 1, 0, 0, 0],
                                                           wall_distance=0.7, wall_angle=-0.3, features=[1.5],
                                                           feature_names=['margin_x']),
        'SelectContact.Response': srv.SelectContact.Response(success=True, right_command=[0.1, 1.2],
                                                             right_probability=0.8, both_command=[0.1, 1.2, -0.3, 1.0],
                                                             both_probability=0.6, best_hands=0, compute_time=0.002),
    }


@pytest.mark.parametrize('name', sorted(samples()))
def test_serialization_round_trip(name):
    value = samples()[name]
    data = serialize_message(value)
    assert deserialize_message(data, type(value)) == value


@pytest.mark.parametrize('name', sorted(samples()))
def test_dict_and_yaml_round_trip(name):
    value = samples()[name]
    assert msg_yaml.dict_to_msg(type(value), msg_yaml.msg_to_dict(value)) == value
    assert msg_yaml.yaml_to_msg(type(value), msg_yaml.msg_to_yaml(value)) == value


def test_constants():
    assert (msg.Fault.PASSIVE, msg.Fault.LOCKED, msg.Fault.AMPUTATED) == (1, 2, 3)
    assert (msg.ContactTargets.HANDS_RIGHT, msg.ContactTargets.HANDS_BOTH) == (0, 1)
    assert [getattr(msg.ExperimentStatus, f'STATE_{s.upper()}') for s in
            ('idle', 'running', 'stopping', 'done', 'failed')] == ['idle', 'running', 'stopping', 'done', 'failed']


def test_the_status_constants_of_episode_result_are_the_core_statuses():
    """EpisodeResult.msg's STATUS_<NAME> is scenario/result.py's <NAME>, and each side has all of them."""
    in_msg = {n[len('STATUS_'):]: getattr(msg.EpisodeResult, n) for n in dir(msg.EpisodeResult)
              if n.startswith('STATUS_')}
    in_core = {n: getattr(result, n) for n in dir(result) if getattr(result, n, None) in result.STATUSES}
    assert in_msg == in_core
    assert sorted(in_msg.values()) == sorted(result.STATUSES) and len(set(result.STATUSES)) == len(result.STATUSES)


def test_every_interface_is_listed_and_importable():
    found = all_interfaces()
    assert {f'mtmb_interfaces/msg/{n}' for n in MESSAGES} <= set(found['msg'])
    assert {f'mtmb_interfaces/srv/{n}' for n in SERVICES} <= set(found['srv'])
    for name in MESSAGES:
        assert msg_yaml.get_interface(f'mtmb_interfaces/msg/{name}') is getattr(msg, name)
    for name in SERVICES:
        assert msg_yaml.get_interface(f'mtmb_interfaces/srv/{name}') is getattr(srv, name)


def test_show_expands_nested_types_and_keeps_constants():
    lines = show_lines('mtmb_interfaces/msg/Situation')
    assert 'Fault[] faults' in lines
    assert '\tuint8 LOCKED=2' in lines and '\tstring joint' in lines
    assert '\tgeometry_msgs/Pose pose' in lines and '\t\tPoint position' in lines
    srv_lines = show_lines('mtmb_interfaces/srv/GetStatus')
    assert '---' in srv_lines and 'ExperimentStatus status' in srv_lines
    assert '\tstring STATE_IDLE="idle"' in srv_lines
