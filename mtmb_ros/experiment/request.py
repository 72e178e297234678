"""The validation boundary of ``start_experiment``: a request becomes a checked plan, or a ``ValueError``.

Everything a request can carry is checked here before any work starts: its fields, its ``config_yaml``, the
node's configuration, a resumed folder's ``config.yaml`` and ``identity.json``, the results folder (confined to
the results root, :mod:`confine`), and the algorithm's parameters (the algorithm is built once, dry). The
message of the ``ValueError`` names the key, the value and what was expected. No ROS here.

Precedence: the node's configuration (or, to resume, the folder's ``config.yaml``), then ``config_yaml``, then
the request's fields. A field that contradicts the same key of ``config_yaml`` is an error, not a silent
override.
"""

from dataclasses import dataclass
import os
import time
from typing import Any, Callable, Dict, Mapping, Optional

from mtmb_ros.config import Config, config_from_dict, merge, parse_mapping, read_mapping
from mtmb_ros.params import show
from . import confine
from . import results as res

#: Request fields -> the experiment key each sets (0 or '' means: not set).
FIELDS = (('algorithm', 'algorithm'), ('budget', 'budget'), ('situations', 'situations'), ('seed', 'seed'))


@dataclass
class StartPlan:
    """A validated ``start_experiment``: the configuration, the folder, and whether it is resumed."""

    cfg: Config
    folder: str
    resume: bool
    root: str

    @property
    def experiment_id(self) -> str:
        return os.path.basename(self.folder)


def _field(request: Mapping[str, Any], name: str, kind: type) -> Any:
    value = request.get(name, kind())
    if not isinstance(value, kind) or isinstance(value, bool):
        raise ValueError(f'{name}: expected {"a string" if kind is str else "an integer"}, got {show(value)}')
    return value


def _snapshot(folder: str) -> Dict[str, Any]:
    """Return the configuration of a folder to resume (its config.yaml), checked."""
    path = os.path.join(folder, 'config.yaml')
    if not os.path.isfile(path):
        raise ValueError(f'results_dir: {folder} has identity.json but no config.yaml; it cannot be resumed')
    raw = read_mapping(path, f'{path}')
    try:
        ident = res.read_json(os.path.join(folder, res.IDENTITY))
    except (OSError, ValueError) as e:
        raise ValueError(f'results_dir: {folder}/{res.IDENTITY} is unreadable ({e})') from None
    if not isinstance(ident, dict):
        raise ValueError(f'results_dir: {folder}/{res.IDENTITY}: expected a JSON object, got {show(ident)}')
    return raw


def plan_start(request: Mapping[str, Any], node_raw: Dict[str, Any], root: str, allow_outside: bool = False,
               cwd: Optional[str] = None, clock: Callable[[], float] = time.time) -> StartPlan:
    """Return the :class:`StartPlan` of a request (a mapping of the StartExperiment fields); ``ValueError``.

    ``node_raw``: the node's merged configuration mapping; ``root``: the results root (a path, resolved from
    ``cwd``); ``allow_outside``: the operator's opt-in to results outside it.
    """
    from mtmb_ros.experiment import folder as folder_of
    config_yaml = _field(request, 'config_yaml', str)
    results_dir = _field(request, 'results_dir', str)
    fields = {key: _field(request, name, str if name == 'algorithm' else int) for name, key in FIELDS}
    root = confine.resolve(confine._as_path(root, 'results root'), cwd)
    folder: Optional[str] = None
    resume = False
    if results_dir.strip():
        folder, resume = confine.results_folder(results_dir, root, allow_outside, cwd)
    over = parse_mapping(config_yaml, 'config_yaml')
    raw = _snapshot(folder) if resume and folder is not None else node_raw
    raw = merge(raw, over)
    section = raw.get('experiment')
    if section is not None and not isinstance(section, dict):
        raise ValueError(f'config section experiment: expected a mapping, got {show(section)}')
    exp = dict(section or {})
    given = (over.get('experiment') or {}) if isinstance(over.get('experiment'), dict) else {}
    for key, value in fields.items():
        if not value:
            continue
        if key in given and given[key] != value:
            raise ValueError(f'{key}: the request field says {show(value)} and config_yaml experiment.{key} says '
                             f'{show(given[key])}; give it once')
        exp[key] = value
    raw['experiment'] = exp
    cfg = config_from_dict(raw)
    _dry_run(cfg)
    e = cfg.experiment
    # The root of new folders and of the situation cache: inside the results root as well.
    exp_root = confine.confine(e.results_root, root, 'experiment.results_root', allow_outside, cwd)
    if os.path.lexists(exp_root) and not os.path.isdir(exp_root):
        raise ValueError(f'experiment.results_root: {exp_root} exists and is not a folder')
    if folder is None:
        folder = folder_of.new_folder(exp_root, e.algorithm, e.seed, clock)
    if resume:      # a folder of another experiment is refused now, not after its preparation
        folder_of.check_identity(folder, cfg)
    return StartPlan(cfg=cfg, folder=folder, resume=resume, root=exp_root)


def _dry_run(cfg: Config) -> None:
    """Build the algorithm once (cheap, no evaluation) so that a bad parameter fails before any work starts."""
    from mtmb_ros.qd import make_algorithm
    from mtmb_ros.qd.space import make_tasks
    e = cfg.experiment
    try:
        make_algorithm(e.algorithm, make_tasks(e.situations, e.hands), e.budget, e.seed, cfg.scenario.max_time,
                       cfg.algorithm_params(), cfg.variation)
    except (ValueError, TypeError, ArithmeticError, KeyError) as err:
        raise ValueError(f'algorithms.{e.algorithm}: {err}') from None


def create(plan: StartPlan) -> None:
    """Write the folder of a new plan (config.yaml, identity.json), whole or not at all; nothing to resume."""
    if plan.resume:
        return
    from mtmb_ros.experiment import folder as folder_of
    try:
        res.create_folder(plan.folder, folder_of.folder_files(plan.cfg))
    except FileExistsError:
        raise ValueError(f'results_dir: {plan.folder} appeared meanwhile; start again') from None
    except OSError as e:
        raise ValueError(f'results_dir: cannot create {plan.folder}: {e.strerror or e}') from None
