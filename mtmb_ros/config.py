"""Configuration: read once from YAML, validated, and passed down as plain dataclasses.

``config/default.yaml`` documents every parameter. A user file only needs the keys it changes; it is merged
over the defaults section by section. Unknown keys and mistyped or out-of-range values raise ``ValueError``
naming the key, the value and what was expected.

Every YAML source of the project (config files, ``config_yaml`` of a request, ``mtmb experiment --set``, a
results folder's ``config.yaml``, ``mtmb up``'s file) is read by :func:`parse_yaml` / :func:`read_yaml`: one
set of limits (size, nesting depth) and one error format with the line and column.
"""

import copy
from dataclasses import dataclass, field
import os
from typing import Any, Dict, Mapping, Optional, Sequence, Tuple

import yaml

from mtmb_ros.control.wbc import WbcConfig
from mtmb_ros.experiment_config import ExperimentConfig
from mtmb_ros.launch_config import LaunchConfig
from mtmb_ros.params import show
from mtmb_ros.qd import registry
from mtmb_ros.qd.analytic import AnalyticConfig
from mtmb_ros.qd.behavior import BehaviorSpace
from mtmb_ros.qd.space import CommandSpace
from mtmb_ros.qd.variation import VariationConfig
from mtmb_ros.scenario.situation import ScenarioConfig
from mtmb_ros.sim.simulator import SimConfig

# ``launch`` is read by ``mtmb up`` only (the nodes to start), ``compare`` by bench/reproduce.py; the other
# sections by the nodes and the core.
SECTIONS = ('simulation', 'controller', 'scenario', 'experiment', 'algorithms', 'variation', 'analytic', 'launch',
            'compare')
MAX_YAML_BYTES = 1 << 20        # a config is a few kB; a request of megabytes is refused before parsing
MAX_DEPTH = 32                  # nesting levels of a config (default.yaml has 4)


class YamlError(ValueError):
    """A YAML source that cannot be read: the message names the source, the line and the column."""


def parse_yaml(text: Any, source: str = 'YAML') -> Any:
    """Return the data of a YAML text; ``YamlError`` (a ``ValueError``) names the source, line and column."""
    if not isinstance(text, str):
        raise YamlError(f'{source}: expected YAML text, got {show(text)}')
    if len(text) > MAX_YAML_BYTES:
        raise YamlError(f'{source}: {len(text)} characters, more than the {MAX_YAML_BYTES} accepted')
    try:
        data = yaml.safe_load(text)
    except yaml.MarkedYAMLError as e:
        mark = e.problem_mark or e.context_mark
        where = f' at line {mark.line + 1}, column {mark.column + 1}' if mark else ''
        raise YamlError(f'{source}: not valid YAML{where}: {e.problem or e.context}') from None
    except yaml.YAMLError as e:
        raise YamlError(f'{source}: not valid YAML: {str(e).splitlines()[0] if str(e) else type(e).__name__}') \
            from None
    except RecursionError:
        raise YamlError(f'{source}: nested too deeply (at most {MAX_DEPTH} levels)') from None
    _check_depth(data, source)
    return data


def _check_depth(data: Any, source: str) -> None:
    """``YamlError`` if ``data`` nests more than MAX_DEPTH levels (checked without recursion)."""
    stack = [(data, 1)]
    while stack:
        item, depth = stack.pop()
        if isinstance(item, (dict, list)):
            if depth > MAX_DEPTH:
                raise YamlError(f'{source}: nested too deeply (at most {MAX_DEPTH} levels)')
            values = item.values() if isinstance(item, dict) else item
            stack.extend((v, depth + 1) for v in values)


def read_yaml(path: str, source: Optional[str] = None) -> Any:
    """Return the data of a YAML file; ``YamlError`` if it cannot be read or parsed."""
    source = source or path
    try:
        with open(path, encoding='utf-8') as f:
            text = f.read(MAX_YAML_BYTES + 1)
    except (OSError, UnicodeDecodeError) as e:
        raise YamlError(f'{source}: cannot read: {getattr(e, "strerror", None) or e}') from None
    return parse_yaml(text, source)


def parse_mapping(text: str, source: str = 'YAML') -> Dict[str, Any]:
    """Return a YAML text that must be a mapping of config sections (empty text: ``{}``)."""
    data = parse_yaml(text, source) if text.strip() else None
    return _mapping(data, source)


def read_mapping(path: str, source: Optional[str] = None) -> Dict[str, Any]:
    """Return a YAML file that must be a mapping of config sections (an empty file: ``{}``)."""
    return _mapping(read_yaml(path, source), source or path)


def _mapping(data: Any, source: str) -> Dict[str, Any]:
    if data is None:
        return {}
    if not isinstance(data, dict):
        raise YamlError(f'{source}: expected a mapping of config sections, got {show(data)}')
    bad = [k for k in data if not isinstance(k, str)]
    if bad:
        raise YamlError(f'{source}: section names must be strings, got {show(bad[0])}')
    return data


#: Comparison labels that are an algorithm with other parameters (``compare.algorithms``).
COMPARE_VARIANTS: Dict[str, Tuple[str, Dict[str, Any]]] = {'grid_paper': ('grid', {'mode': 'paper'})}


@dataclass
class CompareConfig:
    """The ``compare`` section (bench/reproduce.py, bench/comparison.py)."""

    algorithms: Tuple[str, ...] = ('mtmb', 'random', 'grid', 'taskwise')
    replications: int = 3
    stability_time: float = 15.0
    stability_sample: int = 0
    # label -> replications, instead of ``replications`` (comparison)
    runs: Dict[str, int] = field(default_factory=dict)
    rule_sets: Tuple[str, ...] = ()             # stop-rule sets compared (comparison); empty: the scenario's

    @classmethod
    def from_dict(cls, d: Any) -> 'CompareConfig':
        """Build from a mapping; ``ValueError`` names the key."""
        from mtmb_ros.params import from_mapping
        cfg: CompareConfig = from_mapping(cls, d, 'compare')
        return cfg

    def validate(self) -> None:
        known = sorted(registry.ALGORITHMS) + sorted(COMPARE_VARIANTS)
        unknown = [a for a in self.algorithms if a not in known]
        if not self.algorithms or unknown:
            raise ValueError(f'compare.algorithms: expected a non-empty list of {known}, got '
                             f'{list(self.algorithms)}')
        if not isinstance(self.runs, dict) or any(
                k not in self.algorithms or not isinstance(v, int) or isinstance(v, bool) or not 1 <= v <= 10000
                for k, v in self.runs.items()):
            raise ValueError(f'compare.runs: expected a mapping of labels of compare.algorithms to integers in '
                             f'[1, 10000], got {show(self.runs)}')
        from mtmb_ros.scenario.stop_rules import RULE_SETS
        if any(r not in RULE_SETS for r in self.rule_sets) or len(set(self.rule_sets)) != len(self.rule_sets):
            raise ValueError(f'compare.rule_sets: expected distinct names of {list(RULE_SETS)}, got '
                             f'{list(self.rule_sets)}')
        if not 1 <= self.replications <= 10000:
            raise ValueError(f'compare.replications: expected an integer in [1, 10000], got {self.replications}')
        if not 0 < self.stability_time <= 1e4:
            raise ValueError(f'compare.stability_time: expected seconds in (0, 1e4], got {self.stability_time}')
        if not 0 <= self.stability_sample <= 10 ** 7:
            raise ValueError(f'compare.stability_sample: expected an integer in [0, 1e7] (0: every solution), got '
                             f'{self.stability_sample}')


def default_config_path() -> str:
    """``config/default.yaml`` of the source tree (or of the installed share/mtmb_ros)."""
    here = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    path = os.path.join(here, 'config', 'default.yaml')
    if os.path.exists(path):
        return path
    from ament_index_python.packages import get_package_share_directory
    return os.path.join(get_package_share_directory('mtmb_ros'), 'config', 'default.yaml')


@dataclass
class Config:
    """The whole configuration, validated."""

    sim: SimConfig = field(default_factory=SimConfig)
    wbc: WbcConfig = field(default_factory=WbcConfig)
    scenario: ScenarioConfig = field(default_factory=ScenarioConfig)
    experiment: ExperimentConfig = field(default_factory=ExperimentConfig)
    algorithms: Dict[str, Dict[str, Any]] = field(default_factory=dict)     # algorithm name -> its parameters
    variation: VariationConfig = field(default_factory=VariationConfig)
    analytic: AnalyticConfig = field(default_factory=AnalyticConfig)
    launch: LaunchConfig = field(default_factory=LaunchConfig)
    compare: CompareConfig = field(default_factory=CompareConfig)
    raw: Dict[str, Any] = field(default_factory=dict)

    def algorithm_params(self, name: Optional[str] = None) -> Dict[str, Any]:
        """Parameters of algorithm ``name`` (default: the experiment's)."""
        return dict(self.algorithms.get(name or self.experiment.algorithm) or {})

    @property
    def behavior(self) -> BehaviorSpace:
        """Return the behaviour space of the scenario: its command box, cell size and f_max."""
        return BehaviorSpace.of(self.scenario)

    @property
    def commands(self) -> CommandSpace:
        """Return the command space of the scenario (genomes to wall commands)."""
        return self.behavior.commands()


def merge(base: Dict[str, Any], over: Optional[Mapping[str, Any]]) -> Dict[str, Any]:
    """``over`` merged into a copy of ``base``, mapping by mapping."""
    out = copy.deepcopy(base)
    for k, v in (over or {}).items():
        if isinstance(v, dict) and isinstance(out.get(k), dict):
            out[k] = merge(out[k], v)
        else:
            out[k] = copy.deepcopy(v)
    return out


_DEFAULTS: Dict[str, Dict[str, Any]] = {}


def default_raw() -> Dict[str, Any]:
    """Return the mapping of config/default.yaml (read once per process; a copy)."""
    path = default_config_path()
    if path not in _DEFAULTS:
        _DEFAULTS[path] = read_mapping(path)
    return copy.deepcopy(_DEFAULTS[path])


def raw_config(path: Optional[str] = None, overrides: Any = None) -> Dict[str, Any]:
    """Return the merged, unvalidated mapping: defaults, then the file at ``path`` (if any), then ``overrides``."""
    raw = default_raw()
    if path:
        raw = merge(raw, read_mapping(path))
    return merge(raw, _mapping(overrides, 'overrides'))


#: Settings added after results were made, at the value that gives the behaviour from before they existed.
#: Cache keys (the situation caches, the reflex bench's folders) leave them out at that value, so that earlier
#: results are still found; at any other value they are part of the key.
NEUTRAL: Dict[Tuple[str, str], Any] = {
    ('controller', 'hand_orientation_weight'): 0.0, ('controller', 'hand_contact_type'): 'point',
    ('controller', 'hand_patch'): 0.08, ('controller', 'hand_reflex_rpy'): None,
    ('controller', 'qp_scaling'): 'every_step', ('controller', 'qp_iteration_cap'): 0,
    ('controller', 'qp_warm_start'): 'previous',
    ('simulation', 'noslip_iterations'): 0, ('simulation', 'cone'): 'pyramidal', ('simulation', 'impratio'): 1.0,
    ('simulation', 'friction_from'): 'start'}


def key_sections(raw: Mapping[str, Any], sections: Sequence[str]) -> Dict[str, Any]:
    """Return ``{section: mapping}`` of ``raw`` for a cache key: the NEUTRAL settings at their value left out."""
    out = {}
    for sec in sections:
        part = raw.get(sec)
        if isinstance(part, dict):
            part = {k: v for k, v in part.items() if NEUTRAL.get((sec, k), object()) != v}
        out[sec] = part
    return out


def load_config(path: Optional[str] = None, overrides: Any = None) -> Config:
    """Defaults, then the file at ``path`` (if any), then ``overrides`` (a dict of sections), validated."""
    return config_from_dict(raw_config(path, overrides))


def config_from_dict(raw: Any) -> Config:
    """Validate a merged mapping into a :class:`Config`; ``ValueError`` names the key."""
    raw = _mapping(raw, 'config')
    _check_depth(raw, 'config')
    unknown = sorted(set(raw) - set(SECTIONS))
    if unknown:
        raise ValueError(f'unknown config sections {unknown}; known: {list(SECTIONS)}')
    for k in SECTIONS:
        if k in raw and raw[k] is not None and not isinstance(raw[k], dict):
            raise ValueError(f'config section {k}: expected a mapping, got {show(raw[k])}')
    sec = {k: dict(raw.get(k) or {}) for k in SECTIONS}
    sim = SimConfig.from_dict(sec['simulation'])
    # The actuation mode decides the loop: servos follow the open-loop model, torques need feedback.
    for k in ('dt', 'open_loop'):
        if k in sec['controller']:
            raise ValueError(f'controller.{k}: set by the simulation section, not here')
    wbc = WbcConfig.from_dict(dict(sec['controller'], dt=sim.control_dt, open_loop=(sim.actuation == 'position')))
    scen = ScenarioConfig.from_dict(sec['scenario'])
    exp = ExperimentConfig.from_dict(sec['experiment'])
    algorithms = algorithm_params(sec['algorithms'])
    var = VariationConfig.from_dict(sec['variation'])
    # The analytic family keeps the fault time and f_max of the scenario.
    for k in ('f_max', 'fault_time'):
        if k in sec['analytic']:
            raise ValueError(f'analytic.{k}: set by the scenario section, not here')
    ana = AnalyticConfig.from_dict(dict(sec['analytic'], f_max=scen.max_time, fault_time=scen.fault_time))
    launch = LaunchConfig.from_dict(sec['launch'])
    compare = CompareConfig.from_dict(sec['compare'])
    return Config(sim=sim, wbc=wbc, scenario=scen, experiment=exp, algorithms=algorithms, variation=var,
                  analytic=ana, launch=launch, compare=compare, raw=raw)


def algorithm_params(section: Mapping[Any, Any]) -> Dict[str, Dict[str, Any]]:
    """Validate the ``algorithms`` section: every algorithm's parameters against its class's ``Params``."""
    out = {}
    for name, params in section.items():
        if name not in registry.ALGORITHMS:
            raise ValueError(f'algorithms: unknown algorithm {show(name)}; known: {sorted(registry.ALGORITHMS)}')
        if params is None:
            params = {}
        if not isinstance(params, dict):
            raise ValueError(f'algorithms.{name}: expected a mapping of parameters, got {show(params)}')
        out[name] = registry.check_params(name, params)
    return out


def algorithm_defaults() -> Dict[str, Dict[str, Any]]:
    """Return the declared default parameters of every algorithm (what config/default.yaml must say)."""
    return registry.defaults()
