"""The situations of an experiment: sampled once per (seed, physics configuration) and cached on disk.

:func:`sample_situations` draws situation ``i`` of a seed from its own stream (``SeedSequence([seed, i])``),
runs it on the undamaged robot up to the fault time and keeps its snapshot there; a draw whose robot touches
the wall, falls, collides with itself (under the active rule set) or makes the QP fail before the fault is
rejected and drawn again.

Sampling a Talos situation runs it to its fault time (about 4 s of simulation, rejected draws included), so
:func:`talos_situations` keeps the parameters of the accepted draws in ``<results_root>/.situations/<key>.json``;
the key hashes the situation seed and the simulation, controller and scenario sections (anything that can
change acceptance). Situation ``i`` depends only on the seed and ``i``, so a cache of k situations serves any
experiment with up to k of them, and is extended when more are needed.
"""

import hashlib
import json
import os
from typing import Any, Callable, Dict, final, List, Optional, TYPE_CHECKING, TypedDict, Union

import numpy as np

from mtmb_ros.config import key_sections
from mtmb_ros.scenario.situation import draw_situation, Situation, situation_from_dict, SituationMeta
from . import results as res

if TYPE_CHECKING:
    from mtmb_ros.config import Config
    from mtmb_ros.scenario.episode import Evaluator


@final
class AnalyticMeta(TypedDict):
    """A situations.json row of the analytic family (qd/analytic.py): its disc's radius and centres."""

    id: int
    seed: int
    family: str                         # 'analytic'
    radius: float
    centre: Dict[str, List[float]]      # hand -> (X, Z) on the wall


#: A row of a folder's situations.json: a Talos situation's parameters or an analytic one's.
FolderSituation = Union[SituationMeta, AnalyticMeta]


def cache_key(cfg: 'Config') -> str:
    """Return the cache key of the situations of ``cfg`` (16 hex digits)."""
    raw = key_sections(cfg.raw, ('simulation', 'controller', 'scenario'))
    raw['situation_seed'] = cfg.experiment.situation_seed
    return hashlib.sha256(json.dumps(raw, sort_keys=True, default=str).encode()).hexdigest()[:16]


def sample_situation(i: int, seed: int, evaluator: 'Evaluator') -> Situation:
    """Situation ``i`` of the sample drawn from ``seed``, prepared (its fault-time snapshot is set)."""
    cfg = evaluator.cfg.scenario
    rng = np.random.default_rng(np.random.SeedSequence([int(seed), int(i)]))
    for draw in range(cfg.max_draws):
        s = draw_situation(rng, cfg, int(i), int(seed))
        s.draws = draw + 1
        if evaluator.prepare(s) is None:
            return s
    raise RuntimeError(f'situation {i}: {cfg.max_draws} draws were all rejected')


def sample_situations(n: int, seed: int, evaluator: 'Evaluator',
                      progress: Optional[Callable[[int, int], Any]] = None, start: int = 0) -> List[Situation]:
    """Situations ``start`` .. ``n - 1`` of the sample drawn from ``seed``, each prepared; reproducible.

    Situation ``i`` draws from its own stream, so the first k situations of a larger sample are the same as a
    sample of k. ``progress(i + 1, n)`` is called after each.
    """
    if int(n) < 0:
        raise ValueError(f'the number of situations must be >= 0, got {n}')
    out = []
    for i in range(int(start), int(n)):
        out.append(sample_situation(i, seed, evaluator))
        if progress:
            progress(i + 1, n)
    return out


def talos_situations(cfg: 'Config', evaluator: Optional['Evaluator'] = None, cache_dir: Optional[str] = None,
                     progress: Optional[Callable[[int, int], Any]] = None) -> List[Situation]:
    """``cfg.experiment.situations`` Talos situations (core objects, snapshot set only if freshly sampled)."""
    n, seed = cfg.experiment.situations, cfg.experiment.situation_seed
    path = os.path.join(cache_dir, f'{cache_key(cfg)}.json') if cache_dir else None
    cached = res.read_json(path) if path and os.path.exists(path) else []
    out = [situation_from_dict(d, cfg.scenario) for d in cached[:n]]
    if len(out) < n:
        from mtmb_ros.scenario.episode import Evaluator
        out += sample_situations(n, seed, evaluator or Evaluator(cfg), progress, start=len(out))
        if path:
            os.makedirs(os.path.dirname(path), exist_ok=True)
            res.write_json(path, [s.describe() for s in out], indent=1)
    return out


def analytic_meta(cfg: 'Config') -> List[AnalyticMeta]:
    """situations.json rows of the analytic family."""
    from mtmb_ros.experiment.evaluators import analytic_family
    fam = analytic_family(cfg)
    rows: List[AnalyticMeta] = []
    for i in range(cfg.experiment.situations):
        p = fam.situation(i)
        rows.append({'id': i, 'seed': cfg.experiment.situation_seed, 'family': 'analytic',
                     'radius': float(p['radius']),
                     'centre': {h: [float(v) for v in c] for h, c in p['centre'].items()}})
    return rows
