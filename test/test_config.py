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
    ({'controller': {'qp_iteration_cap': -1}}, 'qp_iteration_cap'),
    ({'controller': {'qp_settings': {'max_iter': -3}}}, 'OSQP refuses'),
    ({'controller': {'qp_settings': {'no_such_setting': 1}}}, 'OSQP refuses'),
    ({'controller': {'qp_settings': {'eps_abs': 'small'}}}, 'OSQP refuses'),
    ({'controller': {'qp_settings': {'rho': float('nan')}}}, 'finite'),
    ({'controller': {'qp_settings': [1, 2]}}, 'qp_settings'),
    ({'controller': {'backend': 'proxqp', 'qp_settings': {'alpha': 1.6}}}, 'ProxQP takes'),
    ({'controller': {'backend': 'proxqp', 'qp_settings': {'max_iter': 0}}}, 'ProxQP needs'),
    ({'controller': {'qp_iteration_cap': 2.5}}, 'qp_iteration_cap'),
    ({'controller': {'qp_iteration_cap': True}}, 'qp_iteration_cap'),
    ({'controller': {'qp_warm_start': 'cold'}}, 'qp_warm_start'),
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


@pytest.mark.parametrize('over,match', [
    # The classes of malformed input that once escaped as bare TypeErrors, each now naming its key.
    ({'experiment': 5}, 'config section experiment: expected a mapping, got 5'),
    ({'experiment': [1, 2]}, 'config section experiment: expected a mapping'),
    ({'experiment': {'results_root': None}}, 'experiment.results_root: expected a string, got None'),
    ({'experiment': {'results_root': 5}}, 'experiment.results_root: expected a string'),
    ({'experiment': {'results_root': ['a']}}, 'experiment.results_root: expected a string'),
    ({'experiment': {'results_root': True}}, 'experiment.results_root: expected a string'),
    ({'experiment': {'budget': float('nan')}}, 'experiment.budget: expected an integer, got nan'),
    ({'experiment': {'hands': [['right']]}}, 'experiment.hands: expected a list of strings'),
    ({'experiment': {'hands': 'right'}}, 'experiment.hands: expected a list'),
    ({'experiment': {'situations': 1000000}}, r'experiment.situations: expected an integer in \[1, 10000\]'),
    ({'experiment': {'episode_timeout': float('inf')}}, 'experiment.episode_timeout: expected a finite number'),
    ({'simulation': {'friction': 5}}, 'simulation.friction: expected a list, got 5'),
    ({'simulation': {'friction': [1.0, 'a', 0.0]}}, 'simulation.friction: expected a list of 3 finite numbers'),
    ({'controller': {'qp_settings': [1]}}, 'controller.qp_settings: expected a mapping'),
    ({'controller': {'dt': 0.001}}, 'controller.dt: set by the simulation section'),
    ({'algorithms': {'grid': {'counts': {'right': 5}}}}, 'algorithms.grid.counts: expected a mapping'),
    ({'algorithms': {'grid': {'mode': 'zigzag'}}}, "algorithms.grid.mode: expected 'balanced' or 'paper'"),
    ({'algorithms': {'taskwise': {'init_elites': 0}}}, 'algorithms.taskwise.init_elites: expected an integer >= 1'),
    ({'algorithms': {'mtmb': [1]}}, 'algorithms.mtmb: expected a mapping'),
    ({'launch': {'workers': 'two'}}, 'launch.workers: expected an integer'),
    ({'launch': {'restart_delay': 0}}, 'launch.restart_delay'),
    ({'launch': {'discovery_window': 0}}, 'launch.discovery_window'),
    ({'compare': {'algorithms': ['cmaes']}}, 'compare.algorithms'),
    ({'compare': {'replications': 0}}, 'compare.replications'),
])
def test_malformed_values_name_the_key_the_value_and_what_was_expected(over, match):
    with pytest.raises(ValueError, match=match):
        load_config(overrides=over)


def test_yaml_errors_give_the_line_and_column(tmp_path):
    from mtmb_ros.config import parse_yaml, read_mapping, YamlError
    with pytest.raises(YamlError, match=r'config_yaml: not valid YAML at line 3, column 18: .*found'):
        parse_yaml('experiment:\n  budget: 5\n  hands: [right, }\n', 'config_yaml')
    p = tmp_path / 'list.yaml'
    p.write_text('- 1\n- 2\n')
    with pytest.raises(YamlError, match='list.yaml: expected a mapping of config sections'):
        read_mapping(str(p))
    with pytest.raises(YamlError, match='cannot read'):
        read_mapping(str(tmp_path / 'missing.yaml'))


@pytest.mark.parametrize('text', ['[' * 5000 + ']' * 5000, 'a: ' * 3000 + '1', '{a: ' * 100 + '1' + '}' * 100])
def test_deeply_nested_yaml_is_refused(text):
    from mtmb_ros.config import parse_yaml, YamlError
    with pytest.raises(YamlError, match='nested too deeply|not valid YAML'):
        parse_yaml(text, 'config_yaml')


def test_default_yaml_equals_the_dataclass_defaults():
    # Every default is written twice (config/default.yaml documents it, the dataclass holds it): keep them equal.
    import dataclasses
    from mtmb_ros import config as c

    def plain(v):
        return [plain(x) for x in v] if isinstance(v, (list, tuple)) else v

    def defaults(cls, derived=()):
        return {f.name: plain(getattr(cls(), f.name)) for f in dataclasses.fields(cls) if f.name not in derived}
    raw = c.read_mapping(c.default_config_path())
    expected = {
        'simulation': defaults(c.SimConfig), 'controller': defaults(c.WbcConfig, ('dt', 'open_loop')),
        'scenario': defaults(c.ScenarioConfig), 'experiment': defaults(c.ExperimentConfig),
        'algorithms': c.algorithm_defaults(), 'variation': defaults(c.VariationConfig),
        'analytic': defaults(c.AnalyticConfig, ('f_max', 'fault_time')), 'launch': defaults(c.LaunchConfig),
        'compare': defaults(c.CompareConfig)}
    assert sorted(raw) == sorted(expected) == sorted(c.SECTIONS)
    for section, values in expected.items():
        assert {k: plain(v) for k, v in raw[section].items()} == values, section


def test_a_setting_added_at_its_neutral_value_keeps_the_cache_keys():
    # Settings added after results were made (config.NEUTRAL) leave the keys of those results unchanged at the
    # value that gives the behaviour from before them; any other value makes another key.
    from mtmb_ros import config as c
    from mtmb_ros.experiment.situations import cache_key
    from mtmb_ros.studies.reflex.evaluation import Family
    # Another value of each, with the settings it needs (compared with those settings alone).
    rigid_reflex = {'hand_contact': 'reflex', 'hand_contact_type': 'rigid'}
    others = {('controller', 'hand_orientation_weight'): ({}, 1000.0),
              ('controller', 'hand_contact_type'): ({}, 'rigid'),
              ('controller', 'hand_patch'): ({}, 0.1),
              ('controller', 'hand_reflex_rpy'): (rigid_reflex, [-1.57, 0.0, 0.0]),
              ('controller', 'qp_scaling'): ({'qp_scaling': 'every_step'}, 'cold_start'),
              ('controller', 'qp_iteration_cap'): ({'qp_iteration_cap': 0}, 400),
              ('controller', 'qp_warm_start'): ({'qp_warm_start': 'previous'}, 'extrapolate'),
              ('simulation', 'noslip_iterations'): ({}, 10),
              ('simulation', 'cone'): ({}, 'pyramidal'),
              ('simulation', 'impratio'): ({}, 30.0),
              ('simulation', 'friction_from'): ({'noslip_iterations': 10}, 'touch')}
    assert sorted(others) == sorted(c.NEUTRAL)
    for (section, key), neutral in c.NEUTRAL.items():
        base = c.load_config(overrides={section: {key: neutral}})     # the setting at its neutral value
        without = c.config_from_dict({k: ({kk: vv for kk, vv in v.items() if kk != key} if k == section else v)
                                      for k, v in base.raw.items()})
        assert cache_key(without) == cache_key(base)
        needs, value = others[section, key]
        context = c.load_config(overrides={section: needs})
        other = c.load_config(overrides={section: dict(needs, **{key: value})})
        assert cache_key(other) != cache_key(context)
        assert (Family('talos', None, {section: dict(needs, **{key: value})}).key()
                != Family('talos', None, {section: needs} if needs else None).key())


def test_qp_settings_each_backend_takes_are_accepted():
    osqp = load_config(overrides={'controller': {'qp_settings': {'eps_rel': 1e-4, 'max_iter': 500, 'alpha': 1.8}}})
    assert osqp.wbc.qp_settings == {'eps_rel': 1e-4, 'max_iter': 500, 'alpha': 1.8}
    prox = load_config(overrides={'controller': {'backend': 'proxqp', 'qp_settings': {'eps_abs': 1e-6,
                                                                                      'max_iter': 500}}})
    assert prox.wbc.qp_settings == {'eps_abs': 1e-6, 'max_iter': 500}
