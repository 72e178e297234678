"""Configuration: read once from YAML, validated, and passed down as plain dataclasses.

``config/default.yaml`` documents every parameter. A user file only needs the keys it changes; it is merged
over the defaults section by section. Unknown keys and out-of-range values raise ``ValueError`` with the key.
"""

import copy
from dataclasses import dataclass, field
import os

import yaml

from mtmb_ros.control.wbc import WbcConfig
from mtmb_ros.experiment.spec import ExperimentConfig
from mtmb_ros.qd.analytic import AnalyticConfig
from mtmb_ros.qd.variation import VariationConfig
from mtmb_ros.scenario.situation import ScenarioConfig
from mtmb_ros.sim.simulator import SimConfig

# ``launch`` is read by ``mtmb up`` only (the nodes to start), ``compare`` by bench/reproduce.py; the other
# sections by the nodes and the core.
SECTIONS = ('simulation', 'controller', 'scenario', 'experiment', 'algorithms', 'variation', 'analytic', 'launch',
            'compare')
ALGORITHM_PARAMS = {'mtmb': {'init_elites'}, 'random': set(), 'grid': {'mode', 'counts'},
                    'taskwise': {'init_elites'}}


def default_config_path():
    """``config/default.yaml`` of the source tree (or of the installed share/mtmb_ros)."""
    here = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    path = os.path.join(here, 'config', 'default.yaml')
    if os.path.exists(path):
        return path
    from ament_index_python.packages import get_package_share_directory
    return os.path.join(get_package_share_directory('mtmb_ros'), 'config', 'default.yaml')


@dataclass
class Config:
    """The whole physics configuration."""

    sim: SimConfig = field(default_factory=SimConfig)
    wbc: WbcConfig = field(default_factory=WbcConfig)
    scenario: ScenarioConfig = field(default_factory=ScenarioConfig)
    experiment: ExperimentConfig = field(default_factory=ExperimentConfig)
    algorithms: dict = field(default_factory=dict)     # algorithm name -> its parameters
    variation: VariationConfig = field(default_factory=VariationConfig)
    analytic: AnalyticConfig = field(default_factory=AnalyticConfig)
    raw: dict = field(default_factory=dict)

    def algorithm_params(self, name=None):
        """Parameters of algorithm ``name`` (default: the experiment's)."""
        return dict(self.algorithms.get(name or self.experiment.algorithm) or {})


def merge(base, over):
    """``over`` merged into a copy of ``base``, mapping by mapping."""
    out = copy.deepcopy(base)
    for k, v in (over or {}).items():
        if isinstance(v, dict) and isinstance(out.get(k), dict):
            out[k] = merge(out[k], v)
        else:
            out[k] = v
    return out


def load_config(path=None, overrides=None):
    """Defaults, then the file at ``path`` (if any), then ``overrides`` (a dict of sections)."""
    with open(default_config_path()) as f:
        raw = yaml.safe_load(f) or {}
    if path:
        with open(path) as f:
            try:
                user = yaml.safe_load(f) or {}
            except yaml.YAMLError as e:
                raise ValueError(f'{path}: not valid YAML: {e}') from None
        if not isinstance(user, dict):
            raise ValueError(f'{path}: the top level must be a mapping')
        raw = merge(raw, user)
    raw = merge(raw, overrides or {})
    return config_from_dict(raw)


def config_from_dict(raw):
    """Validate a merged mapping into a :class:`Config`."""
    unknown = sorted(set(raw) - set(SECTIONS))
    if unknown:
        raise ValueError(f'unknown config sections {unknown}; known: {list(SECTIONS)}')
    for k in SECTIONS:
        if k in raw and raw[k] is not None and not isinstance(raw[k], dict):
            raise ValueError(f'config section {k!r} must be a mapping')
    try:
        sim = SimConfig.from_dict(raw.get('simulation'))
        # The actuation mode decides the loop: servos follow the open-loop model, torques need feedback.
        wbc = WbcConfig.from_dict(dict(raw.get('controller') or {}, dt=sim.control_dt,
                                       open_loop=(sim.actuation == 'position')))
        scen = ScenarioConfig.from_dict(raw.get('scenario'))
        if scen.stop_rules == 'robot_meshes' and not sim.self_contacts:
            raise ValueError('scenario.stop_rules robot_meshes needs simulation.self_contacts: true '
                             '(without robot-robot contacts there is nothing to detect)')
        exp = ExperimentConfig.from_dict(raw.get('experiment'))
        algorithms = _algorithm_params(raw.get('algorithms') or {})
        var = VariationConfig.from_dict(raw.get('variation'))
        # The analytic family keeps the fault time and f_max of the scenario.
        ana = AnalyticConfig.from_dict(dict(raw.get('analytic') or {}, f_max=scen.max_time,
                                            fault_time=scen.fault_time))
    except TypeError as e:
        raise ValueError(f'bad config value: {e}') from None
    return Config(sim=sim, wbc=wbc, scenario=scen, experiment=exp, algorithms=algorithms, variation=var,
                  analytic=ana, raw=raw)


def _algorithm_params(section):
    out = {}
    for name, params in section.items():
        if name not in ALGORITHM_PARAMS:
            raise ValueError(f'algorithms: unknown algorithm {name!r}; known: {sorted(ALGORITHM_PARAMS)}')
        params = dict(params or {})
        unknown = sorted(set(params) - ALGORITHM_PARAMS[name])
        if unknown:
            raise ValueError(f'algorithms.{name}: unknown parameters {unknown}')
        out[name] = params
    return out
