"""Configuration: read once from YAML, validated, and passed down as plain dataclasses.

``config/default.yaml`` documents every parameter. A user file only needs the keys it changes; it is merged
over the defaults section by section. Unknown keys and out-of-range values raise ``ValueError`` with the key.
"""

from dataclasses import dataclass, field
import copy
import os

import yaml

from mtmb_ros.control.wbc import WbcConfig
from mtmb_ros.scenario.situation import ScenarioConfig
from mtmb_ros.sim.simulator import SimConfig

SECTIONS = ('simulation', 'controller', 'scenario')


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
    raw: dict = field(default_factory=dict)


def _merge(base, over):
    out = copy.deepcopy(base)
    for k, v in (over or {}).items():
        if isinstance(v, dict) and isinstance(out.get(k), dict):
            out[k] = _merge(out[k], v)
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
        raw = _merge(raw, user)
    raw = _merge(raw, overrides or {})
    return config_from_dict(raw)


def config_from_dict(raw):
    """Validate a merged mapping into a :class:`Config`."""
    for k in ('simulation', 'controller', 'scenario'):
        if k in raw and not isinstance(raw[k], dict):
            raise ValueError(f'config section {k!r} must be a mapping')
    try:
        sim = SimConfig.from_dict(raw.get('simulation'))
        # The actuation mode decides the loop: servos follow the open-loop model, torques need feedback.
        wbc = WbcConfig.from_dict(dict(raw.get('controller') or {}, dt=sim.control_dt,
                                       open_loop=(sim.actuation == 'position')))
        scen = ScenarioConfig.from_dict(raw.get('scenario'))
    except TypeError as e:
        raise ValueError(f'bad config value: {e}') from None
    return Config(sim=sim, wbc=wbc, scenario=scen, raw=raw)
