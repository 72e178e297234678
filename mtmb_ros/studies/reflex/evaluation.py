"""The pieces of the reflex benchmark (bench/policy.py) that run episodes: training runs and held-out grids.

Each function takes one picklable job and builds what it needs in its own process (a spawn pool runs them):

- :func:`train_chunk`: one in-process MTMB-MAP-Elites experiment over a chunk of training situations (situation
  seed ``seed``, situations ``0..n-1``, both hand sets), resumable from its log; writes the situation features
  (``features.json``) beside its results;
- :func:`test_grid`: every contact of the dense grids on one held-out situation (saved or not), cached;
- :func:`extra_outcomes`: the contacts a policy or a baseline picks off the grid;
- :class:`Outcomes`: whether a contact saves a held-out situation, from its grid or those extra episodes.

A *family* is where episodes come from: Talos (the physics) or the analytic test family (microseconds, a check
of the tooling, never a result about Talos).
"""

import json
import os
import time
from typing import Any, Dict, List, Optional, Sequence, Tuple, TYPE_CHECKING, TypedDict

import numpy as np

from mtmb_ros.config import key_sections
from mtmb_ros.experiment import results as res
from mtmb_ros.reflex import candidates as cand
from mtmb_ros.reflex import features as feat
from mtmb_ros.reflex.data import GridRecord, outcomes
from mtmb_ros.scenario.result import EpisodeResult
from mtmb_ros.scenario.situation import SituationMeta

if TYPE_CHECKING:
    from mtmb_ros.config import Config
    from mtmb_ros.qd.analytic import AnalyticFamily
    from mtmb_ros.scenario.episode import Evaluator

FEATURES_FILE = 'features.json'


class FeaturesJson(TypedDict):
    """A training folder's ``features.json``: the features of each of its situations (by id, as a string)."""

    situation_seed: int
    feature_names: List[str]
    features: Dict[str, List[float]]


class ChunkRun(TypedDict):
    """What :func:`train_chunk` did: its folder, the episodes of its log and of this run, its minutes."""

    folder: str
    episodes: int
    new_episodes: int
    minutes: float


class Family:
    """Episodes of one family under a configuration (the config file and overrides of the benchmark)."""

    def __init__(self, name: str, config: Optional[str] = None, overrides: Optional[Dict[str, Any]] = None) -> None:
        """Build the configuration of family ``name`` ('talos' or 'analytic')."""
        from mtmb_ros.config import load_config
        if name not in ('talos', 'analytic'):
            raise ValueError(f"family must be 'talos' or 'analytic', got {name!r}")
        self.name, self.config, self.overrides = name, config, dict(overrides or {})
        self.cfg = load_config(config, self.overrides)
        self.f_max = self.cfg.analytic.f_max if name == 'analytic' else self.cfg.scenario.max_time
        self._ev: Optional['Evaluator'] = None

    def key(self) -> str:
        """Return 8 hex digits naming the physics and task configuration (folders of another one never mix)."""
        import hashlib
        raw = key_sections(self.cfg.raw, [k for k in self.cfg.raw if k not in ('experiment', 'launch', 'compare')])
        raw['family'] = self.name
        return hashlib.sha256(json.dumps(raw, sort_keys=True, default=str).encode()).hexdigest()[:8]

    def __reduce__(self) -> Tuple[Any, Tuple[Any, ...]]:
        """Pickle as its parameters: a worker process rebuilds it once (and its evaluator) for all its jobs."""
        return _family, (self.name, self.config, json.dumps(self.overrides, sort_keys=True))

    @property
    def evaluator(self) -> 'Evaluator':
        """Return the in-process Talos episode runner, built on first use."""
        if self._ev is None:
            from mtmb_ros.scenario.episode import Evaluator
            self._ev = Evaluator(self.cfg)
        return self._ev

    def feature_names(self) -> List[str]:
        """Return the names of the situation features of this family."""
        if self.name == 'analytic':
            return list(feat.ANALYTIC_NAMES)
        from mtmb_ros.robot.model import load_description
        return feat.talos_names(load_description().joint_names)

    def experiment_config(self, seed: int, n: int, budget: int, algorithm_seed: int = 1) -> 'Config':
        """Return the configuration of an MTMB-MAP-Elites experiment over situations ``0..n-1`` of ``seed``."""
        from mtmb_ros.config import load_config
        over = dict(self.overrides)
        over['experiment'] = {**dict(over.get('experiment') or {}), 'algorithm': 'mtmb', 'family': self.name,
                              'situations': int(n), 'situation_seed': int(seed), 'budget': int(budget),
                              'seed': int(algorithm_seed), 'hands': ['right', 'both']}
        return load_config(self.config, over)

    def analytic(self, seed: int) -> 'AnalyticFamily':
        """Return the analytic family of situation seed ``seed`` (its situations do not depend on its size)."""
        from mtmb_ros.qd.analytic import AnalyticFamily
        return AnalyticFamily(1, seed, self.cfg.analytic, self.cfg.behavior)

    def situation(self, seed: int, i: int, described: Optional[SituationMeta] = None) -> Tuple[Any, np.ndarray]:
        """Return (situation, features) of situation ``i`` of ``seed``; Talos ones are prepared (snapshot set).

        ``described`` (a Talos ``Situation.describe()``) skips the draws of sampling.
        """
        if self.name == 'analytic':
            fam = self.analytic(seed)
            return (fam, int(i)), feat.analytic_features(fam, i)
        from mtmb_ros.experiment.situations import sample_situation
        from mtmb_ros.scenario.situation import situation_from_dict
        if described is None:
            s = sample_situation(i, seed, self.evaluator)
        else:
            s = situation_from_dict(described, self.cfg.scenario)
            why = self.evaluator.prepare(s)
            if why is not None:
                raise ValueError(f'situation {i} of seed {seed} cannot be prepared: {why}')
        return s, feat.situation_features(s)

    def saves(self, situation: Any, hands: str, command: Sequence[float]) -> bool:
        """Run one episode; return True when ``command`` saves the task (``situation``, ``hands``)."""
        if self.name == 'analytic':
            fam, i = situation
            f, cell, _, _ = fam.evaluate(i, hands, fam.space.genome(np.asarray(command, dtype=float)))
            return cand.saves(f, cell, self.f_max)
        r = self.evaluator.evaluate(situation, hands, tuple(command))
        return cand.saves(r.fitness, r.cells, self.f_max)


_FAMILIES: Dict[Tuple[str, Optional[str], str], Family] = {}


def _family(name: str, config: Optional[str], overrides: str) -> Family:
    key = (name, config, overrides)
    if key not in _FAMILIES:
        _FAMILIES[key] = Family(name, config, json.loads(overrides))
    return _FAMILIES[key]


def train_chunk(job: Tuple[Family, str, int, int, int, str]) -> ChunkRun:
    """Run (or resume) one training experiment; return its folder, episodes and minutes.

    ``job``: (family, folder, situation seed, situations, budget, situation cache folder).
    """
    from mtmb_ros.experiment import evaluators, runner
    from mtmb_ros.experiment import situations as sits
    family, folder, seed, n, budget, cache_dir = job
    t0 = time.perf_counter()
    cfg = family.experiment_config(seed, n, budget)
    if family.name == 'analytic':
        meta: Sequence[sits.FolderSituation] = sits.analytic_meta(cfg)
        evaluate = evaluators.analytic_evaluator(evaluators.analytic_family(cfg))
        fam = family.analytic(seed)
        feats = {i: feat.analytic_features(fam, i) for i in range(n)}
    else:
        ev = family.evaluator
        core = sits.talos_situations(cfg, ev, cache_dir=cache_dir)
        meta = [s.describe() for s in core]

        def evaluate(task: Any, command: Sequence[float], genome: Any) -> EpisodeResult:
            return ev.evaluate(core[task.situation], task.hands, command)
        feats = {}
    exp = runner.Experiment(folder, cfg, meta)
    ran = exp.evaluations
    if not exp.done:
        runner.run_serial(exp, evaluate)
    exp.finish(plots=False)
    path = os.path.join(folder, FEATURES_FILE)
    if family.name == 'talos' and not os.path.exists(path):
        for s in core:
            if s.snapshot is None:       # from the cache and never evaluated in this process
                why = ev.prepare(s)
                if why is not None:
                    raise ValueError(f'training situation {s.id} of seed {seed} cannot be prepared: {why}')
            feats[s.id] = feat.situation_features(s)
    if feats:
        written: FeaturesJson = {'situation_seed': seed, 'feature_names': family.feature_names(),
                                 'features': {str(i): [float(v) for v in x] for i, x in feats.items()}}
        res.write_json(path, written)
    return {'folder': folder, 'episodes': exp.evaluations, 'new_episodes': exp.evaluations - ran,
            'minutes': (time.perf_counter() - t0) / 60}


def read_features(folder: str) -> Tuple[int, List[str], Dict[int, np.ndarray]]:
    """Return (situation seed, feature names, {situation id: features}) of a training folder."""
    d: FeaturesJson = res.read_json(os.path.join(folder, FEATURES_FILE))
    return int(d['situation_seed']), list(d['feature_names']), {int(k): np.asarray(v, dtype=float)
                                                                for k, v in d['features'].items()}


def test_grid(job: Tuple[Family, int, int, int, int, str]) -> GridRecord:
    """Evaluate the dense grids on one held-out situation; cached in ``path`` (JSON), which a rerun reads.

    ``job``: (family, situation seed, situation, right grid size G, both grid size B, path). Returns
    ``{'situation', 'features', 'describe', 'right': [saved per G x G command], 'both': [... per B^4]}``.
    """
    family, seed, i, g, b, path = job
    if os.path.exists(path):
        d = res.read_json(path)
        if d.get('grid') == g and d.get('both_grid') == b:
            return d
    t0 = time.perf_counter()
    s, x = family.situation(seed, i)
    sc = family.cfg.scenario
    out: GridRecord = {'seed': seed, 'situation': i, 'grid': g, 'both_grid': b,
                       'features': [float(v) for v in x],
                       'describe': None if family.name == 'analytic' else s.describe(),
                       'right': [family.saves(s, 'right', c) for c in cand.grid('right', sc, g)],
                       'both': [family.saves(s, 'both', c) for c in cand.grid('both', sc, b)],
                       'episodes': g * g + b ** 4, 'seconds': time.perf_counter() - t0}
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    tmp = path + '.tmp'
    with open(tmp, 'w') as f:
        json.dump(out, f)
    os.replace(tmp, path)
    return out


def extra_outcomes(job: Tuple[Family, GridRecord, List[Tuple[str, Tuple[float, ...]]]]) -> List[bool]:
    """Run the given (hands, command) episodes on one held-out situation (a :func:`test_grid` record)."""
    family, rec, commands = job
    s, _ = family.situation(rec['seed'], rec['situation'], rec.get('describe'))
    return [family.saves(s, h, c) for h, c in commands]


class Outcomes:
    """Whether a contact saves a held-out situation: the grid's answer, else an extra episode (cached)."""

    def __init__(self, path: str, grids: Dict[str, np.ndarray], family: Family,
                 recs: Sequence[GridRecord]) -> None:
        """Answer from ``recs`` (:func:`test_grid` records on ``grids``), and from the episode cache ``path``."""
        self.grids, self.family, self.recs, self.path = grids, family, recs, path
        self.known: Dict[Tuple[int, str, Tuple[float, ...]], bool] = {}
        if os.path.exists(self.path):
            with open(self.path) as f:
                for line in f:
                    d = json.loads(line)
                    self.known[(d['situation'], d['hands'], tuple(d['command']))] = d['saved']
        self.wanted: set = set()
        self.extra_episodes = 0

    def _grid_index(self, hands: str, command: Sequence[float]) -> Optional[int]:
        d = np.abs(self.grids[hands] - np.asarray(command)).max(axis=1)
        k = int(np.argmin(d))
        return k if d[k] < 1e-9 else None

    def want(self, i: int, hands: str, command: Sequence[float]) -> None:
        """Note a contact to know on held-out situation ``i`` (an episode unless it is on the grid or known)."""
        key = (i, hands, tuple(round(float(c), 9) for c in command))
        if self._grid_index(hands, command) is None and key not in self.known:
            self.wanted.add(key)

    def run(self, pool: Any) -> None:
        """Simulate the wanted contacts (one job per situation) and append them to the cache."""
        per: Dict[int, List[Tuple[str, Tuple[float, ...]]]] = {}
        for i, h, c in sorted(self.wanted):
            per.setdefault(i, []).append((h, c))
        jobs = [(self.family, self.recs[i], cmds) for i, cmds in per.items()]
        os.makedirs(os.path.dirname(self.path), exist_ok=True)
        with open(self.path, 'a') as f:
            for (i, cmds), saved in zip(per.items(), pool.imap(extra_outcomes, jobs)):
                for (h, c), s in zip(cmds, saved):
                    self.known[(i, h, c)] = bool(s)
                    f.write(json.dumps({'situation': i, 'hands': h, 'command': list(c), 'saved': bool(s)}) + '\n')
                    self.extra_episodes += 1
        self.wanted.clear()

    def saves(self, i: int, hands: str, command: Sequence[float]) -> bool:
        """Return whether ``command`` of ``hands`` saves held-out situation ``i`` (grid or simulated)."""
        k = self._grid_index(hands, command)
        if k is not None:
            return bool(outcomes(self.recs[i], hands)[k])
        return self.known[(i, hands, tuple(round(float(c), 9) for c in command))]
