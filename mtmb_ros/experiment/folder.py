"""An experiment's folder: what makes it this experiment's (identity), its name, and the episodes beside it.

``identity.json`` holds what must match to resume a folder (the experiment keys, the algorithm's parameters,
the variation); ``config.yaml`` the configuration as run. With ``experiment.reuse_episodes`` an experiment
takes the episodes its sibling folders already ran on the same physics, controller, task and situations
(:func:`sibling_episodes`).
"""

import os
import time
from typing import Any, Callable, Dict, Sequence, Tuple, TYPE_CHECKING

from mtmb_ros.qd.space import Task
from mtmb_ros.scenario.result import EpisodeResult, WORKER_TIMEOUT
from . import results as res

if TYPE_CHECKING:
    from mtmb_ros.config import Config

# Config sections that do not change an episode's result (the algorithm, its budget, the launcher, the report).
NOT_EPISODE = ('experiment', 'algorithms', 'variation', 'launch', 'compare')
# The keys of the experiment that a resumed folder must share with the new request.
IDENTITY = ('algorithm', 'budget', 'situations', 'situation_seed', 'seed', 'hands', 'family')
EpisodeKey = Tuple[int, str, Tuple[float, ...]]      # (situation, hands, command), see sibling_episodes


def experiment_identity(cfg: 'Config') -> Dict[str, Any]:
    """Return what must match to resume a folder: experiment keys, algorithm parameters, variation."""
    e = cfg.experiment
    ident = {k: (list(v) if isinstance(v, tuple) else v) for k, v in ((k, getattr(e, k)) for k in IDENTITY)}
    ident['algorithm_params'] = cfg.algorithm_params()
    ident['variation'] = dict(cfg.raw.get('variation') or {})
    return ident


def folder_files(cfg: 'Config') -> Dict[str, object]:
    """Return the files that make a folder this experiment's: config.yaml (as run) and identity.json."""
    ident = experiment_identity(cfg)
    snapshot = dict(cfg.raw)
    snapshot['experiment'] = {**dict(cfg.raw.get('experiment') or {}), **ident}
    snapshot['experiment'].pop('algorithm_params', None)
    snapshot['experiment'].pop('variation', None)
    return {'config.yaml': snapshot, res.IDENTITY: ident}


def check_identity(folder: str, cfg: 'Config') -> None:
    """Raise ValueError unless ``folder``'s identity.json is the experiment of ``cfg`` (the one to resume)."""
    ident = experiment_identity(cfg)
    path = os.path.join(folder, res.IDENTITY)
    try:
        old = res.read_json(path)
    except (OSError, ValueError) as e:
        raise ValueError(f'{path}: unreadable ({e})') from None
    if not isinstance(old, dict):
        raise ValueError(f'{path}: expected a JSON object, got {type(old).__name__}')
    diff = sorted(k for k in set(old) | set(ident) if old.get(k) != ident.get(k))
    if diff:
        raise ValueError(f'{folder} holds another experiment (differs in {", ".join(diff)}); '
                         f'use a new results_dir or the same settings to resume')


def new_folder(root: str, algorithm: str, seed: int, clock: Callable[[], float] = time.time) -> str:
    """Return a new experiment folder name under ``root``: ``<algorithm>-s<seed>-<UTC time>``."""
    stamp = time.strftime('%Y%m%d-%H%M%S', time.gmtime(clock()))
    base = os.path.join(root, f'{algorithm}-s{seed}-{stamp}')
    path, k = base, 1
    while os.path.exists(path):
        k += 1
        path = f'{base}-{k}'
    return path


def episode_key(task: Task, command: Sequence[float]) -> EpisodeKey:
    """Return what an episode is a function of, besides the configuration: situation, hands, command."""
    return task.situation, task.hands, tuple(float(c) for c in command)


def sibling_episodes(folder: str) -> Dict[EpisodeKey, EpisodeResult]:
    """Episodes already run by the experiments beside ``folder`` on the same config and situations.

    Returns ``{(situation, hands, command): result}`` from their logs; an episode is a deterministic function
    of these and the config (its result does not depend on the worker or the order: tested bit for bit), so
    such a result is what running it again would give. Lost-worker rows are left out; a reused result took
    no wall time.
    """
    import yaml

    def sections(path: str) -> Dict[str, object]:
        with open(path) as f:
            raw = yaml.safe_load(f) or {}
        for key in NOT_EPISODE:         # what is run and how may differ; the physics, controller and task may not
            raw.pop(key, None)
        return dict(raw)
    mine = sections(os.path.join(folder, 'config.yaml'))
    situations = res.read_json(os.path.join(folder, 'situations.json'))
    parent, name = os.path.split(os.path.abspath(folder))
    known: Dict[EpisodeKey, EpisodeResult] = {}
    for other in sorted(os.listdir(parent)):
        path = os.path.join(parent, other)
        if other == name or not os.path.exists(os.path.join(path, res.LOG)):
            continue
        try:
            same = (sections(os.path.join(path, 'config.yaml')) == mine
                    and res.read_json(os.path.join(path, 'situations.json')) == situations)
        except (OSError, ValueError, yaml.YAMLError):
            continue
        if not same:
            continue
        for row in res.read_rows(os.path.join(path, res.LOG)):
            if row.status != WORKER_TIMEOUT:
                known.setdefault((row.situation, row.hands, tuple(float(c) for c in row.command)), row.result())
    return known
