"""Configuration loading and validation."""

import pytest

from mtmb_ros.config import load_config


def test_defaults_load():
    cfg = load_config()
    assert cfg.sim.actuation == 'position' and cfg.wbc.open_loop
    assert cfg.wbc.backend == 'osqp' and cfg.scenario.max_time == 10.0
    assert cfg.wbc.dt == cfg.sim.control_dt


def test_torque_actuation_closes_the_loop():
    cfg = load_config(overrides={'simulation': {'actuation': 'torque'}})
    assert not cfg.wbc.open_loop


@pytest.mark.parametrize('over,match', [
    ({'simulation': {'timestep': -1}}, 'timestep'),
    ({'simulation': {'control_dt': 0.003}}, 'multiple'),
    ({'controller': {'backend': 'cplex'}}, None),
    ({'controller': {'hand_weight': -1.0}}, 'hand_weight'),
    ({'controller': {'no_such_key': 1}}, 'unknown controller'),
    ({'scenario': {'wall_distance': [1.0, 0.4]}}, 'wall_distance'),
    ({'scenario': 3}, 'mapping'),
    ({'experiment': {'algorithm': 'cma-es'}}, 'unknown algorithm'),
    ({'experiment': {'budget': 0}}, 'budget'),
    ({'experiment': {'budget': 2.5}}, 'integer'),
    ({'experiment': {'hands': ['left']}}, 'hands'),
    ({'experiment': {'family': 'pendulum'}}, 'family'),
    ({'algorithms': {'mtmb': {'sigma': 1}}}, 'unknown parameters'),
    ({'algorithms': {'cmaes': {}}}, 'unknown algorithm'),
    ({'variation': {'operator': 'blx'}}, 'operator'),
    ({'variation': {'mutation_rate': 2.0}}, 'mutation_rate'),
    ({'no_such_section': {}}, 'unknown config sections'),
])
def test_out_of_range_values_raise_value_error(over, match):
    with pytest.raises(ValueError, match=match):
        cfg = load_config(overrides=over)
        from mtmb_ros.control.wbc import WholeBodyController
        from mtmb_ros.robot.model import load_description
        WholeBodyController(load_description(), cfg.wbc)     # the backend name is checked here


def test_malformed_yaml_file(tmp_path):
    p = tmp_path / 'bad.yaml'
    p.write_text('simulation: [unclosed\n')
    with pytest.raises(ValueError, match='not valid YAML'):
        load_config(str(p))
