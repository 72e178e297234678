"""The situations of an experiment: sampled once per (seed, physics configuration) and cached on disk.

Sampling a Talos situation runs it to its fault time (about 4 s of simulation, rejected draws included), so
the parameters of the accepted draws are kept in ``<results_root>/.situations/<key>.json``; the key hashes the
situation seed and the simulation, controller and scenario sections (anything that can change acceptance).
Situation ``i`` depends only on the seed and ``i``, so a cache of k situations serves any experiment with up to
k of them, and is extended when more are needed.
"""

import hashlib
import json
import os
from typing import Any, Callable, Dict, List, Optional, TYPE_CHECKING

from . import results as res

if TYPE_CHECKING:
    from mtmb_ros.config import Config
    from mtmb_ros.scenario.episode import Evaluator
    from mtmb_ros.scenario.situation import Situation


def cache_key(cfg: 'Config') -> str:
    """Return the cache key of the situations of ``cfg`` (16 hex digits)."""
    raw = {k: cfg.raw.get(k) for k in ('simulation', 'controller', 'scenario')}
    raw['situation_seed'] = cfg.experiment.situation_seed
    return hashlib.sha256(json.dumps(raw, sort_keys=True, default=str).encode()).hexdigest()[:16]


def talos_situations(cfg: 'Config', evaluator: Optional['Evaluator'] = None, cache_dir: Optional[str] = None,
                     progress: Optional[Callable[[int, int], Any]] = None) -> List['Situation']:
    """``cfg.experiment.situations`` Talos situations (core objects, snapshot set only if freshly sampled)."""
    from mtmb_ros.scenario.situation import sample_situation, situation_from_dict
    n, seed = cfg.experiment.situations, cfg.experiment.situation_seed
    path = os.path.join(cache_dir, f'{cache_key(cfg)}.json') if cache_dir else None
    cached = res.read_json(path) if path and os.path.exists(path) else []
    out = [situation_from_dict(d, cfg.scenario) for d in cached[:n]]
    if len(out) < n:
        from mtmb_ros.scenario.episode import Evaluator
        ev = evaluator or Evaluator(cfg)
        for i in range(len(out), n):
            out.append(sample_situation(i, seed, ev))
            if progress:
                progress(i + 1, n)
        if path:
            os.makedirs(os.path.dirname(path), exist_ok=True)
            res.write_json(path, [s.describe() for s in out], indent=1)
    return out


def analytic_meta(cfg: 'Config') -> List[Dict[str, Any]]:
    """situations.json rows of the analytic family."""
    from mtmb_ros.experiment.runner import analytic_family
    fam = analytic_family(cfg)
    rows = []
    for i in range(cfg.experiment.situations):
        p = fam.situation(i)
        rows.append({'id': i, 'seed': cfg.experiment.situation_seed, 'family': 'analytic',
                     'radius': float(p['radius']),
                     'centre': {h: [float(v) for v in c] for h, c in p['centre'].items()}})
    return rows
