"""Training rows of the reflex: (situation features, hand set, command) -> saved, from MTMB-MAP-Elites runs.

Every evaluation of a run is a row (the whole log, failures included: the learner must see what does not
save). A row's *group* is its situation (situation seed, id): validation and the learning curve split by
group, so that a held-out situation is never seen in training. A set also counts, per situation, the simulated
episodes behind its rows (an evaluation or a grid contact one each; a log row reused from a sibling
experiment's log none): the cost the learning curve is measured in. Rows of a lost worker (``worker_timeout``) say
nothing about the robot and are left out. The commands that saved a training situation are candidates of the
policy, and the one that saved the most of them is the "most frequent contact" baseline.
"""

from collections import Counter
from dataclasses import dataclass, field
import os
import tempfile
from typing import Callable, Dict, Iterable, List, Mapping, NotRequired, Optional, Sequence, Tuple, TYPE_CHECKING, \
    TypedDict

import numpy as np

from mtmb_ros.experiment import results as res
from mtmb_ros.experiment.log_row import LogJson
from mtmb_ros.scenario.situation import SituationMeta
from . import features as feat

if TYPE_CHECKING:
    from mtmb_ros.config import Config
    from mtmb_ros.experiment.dataset import DatasetMeta

HANDS = ('right', 'both')
Key = Tuple[int, int]        # (situation seed, situation id)


class GridRecord(TypedDict):
    """Whether each dense-grid contact saves one situation (``mtmb_ros.studies.reflex.evaluation.test_grid``).

    ``right`` and ``both``: saved per contact of the ``grid`` x ``grid`` right-hand grid and of the
    ``both_grid``^4 both-hands grid, in grid order (``candidates.grid``); ``features``: the situation's.
    """

    seed: int
    situation: int
    grid: int
    both_grid: int
    features: List[float]
    right: List[bool]
    both: List[bool]
    describe: NotRequired[Optional[SituationMeta]]      # the situation's parameters; None on the analytic family
    episodes: NotRequired[int]
    seconds: NotRequired[float]


def outcomes(rec: GridRecord, hands: str) -> List[bool]:
    """Return the saved flags of ``rec``'s grid of hand set ``hands``."""
    if hands not in HANDS:
        raise ValueError(f'hands must be one of {HANDS}, got {hands!r}')
    return rec['right'] if hands == 'right' else rec['both']


@dataclass
class TrainingSet:
    """Rows for the reflex model; ``group[i]`` indexes ``groups`` (the situation of row ``i``)."""

    feature_names: List[str]
    features: np.ndarray          # (N, F) situation features of each row
    hands: np.ndarray             # (N,) int8: 0 right hand, 1 both hands
    command: np.ndarray           # (N, 4) m; NaN for the left hand of a right-hand row
    saved: np.ndarray             # (N,) bool
    group: np.ndarray             # (N,) int
    groups: List[Key] = field(default_factory=list)
    family: str = 'talos'
    episodes: Dict[Key, int] = field(default_factory=dict)     # simulated episodes per situation of the rows

    def __len__(self) -> int:
        """Return the number of rows."""
        return int(self.saved.shape[0])

    def rows(self, hands: str) -> np.ndarray:
        """Return the indices of the rows of ``hands``."""
        return np.flatnonzero(self.hands == HANDS.index(hands))

    def subset(self, groups: Iterable[int]) -> 'TrainingSet':
        """Return the rows of the given group indices (group numbering kept)."""
        keep = np.isin(self.group, np.fromiter(groups, dtype=int))
        kept = {self.groups[g] for g in np.unique(self.group[keep])}
        return TrainingSet(self.feature_names, self.features[keep], self.hands[keep], self.command[keep],
                           self.saved[keep], self.group[keep], list(self.groups), self.family,
                           {k: v for k, v in self.episodes.items() if k in kept})

    def episode_count(self) -> int:
        """Return the simulated episodes behind the rows (see :func:`log_episodes`)."""
        return int(sum(self.episodes.values()))

    def situations(self) -> List[int]:
        """Return the group indices present (sorted)."""
        return sorted(int(g) for g in np.unique(self.group))


def from_log_rows(rows: Iterable[LogJson], features_of: Callable[[Key], Optional[np.ndarray]],
                  situation_seed: int, feature_names: Sequence[str], f_max: float,
                  family: str = 'talos') -> TrainingSet:
    """Build a set from evaluation log rows of one situation seed; ``features_of(key)`` None drops the rows."""
    return merge([_from_rows(rows, features_of, situation_seed, feature_names, f_max, family)])


def _from_rows(rows: Iterable[LogJson], features_of: Callable[[Key], Optional[np.ndarray]],
               seed: int, names: Sequence[str], f_max: float, family: str) -> TrainingSet:
    from .candidates import saves
    rows = list(rows)        # read twice: the rows, then the episodes
    cache: Dict[Key, Optional[np.ndarray]] = {}
    keys: List[Key] = []
    fx: List[np.ndarray] = []
    hands, cmds, saved = [], [], []
    for r in rows:
        if r.get('status') == 'worker_timeout' or r['hands'] not in HANDS:
            continue
        key = (int(seed), int(r['situation']))
        if key not in cache:
            cache[key] = features_of(key)
        x = cache[key]
        if x is None:
            continue
        c = np.full(4, np.nan)
        c[:len(r['command'])] = r['command']
        keys.append(key)
        fx.append(x)
        hands.append(HANDS.index(r['hands']))
        cmds.append(c)
        got = r.get('cells')
        cells = None if got is None else tuple(got)
        saved.append(saves(float(r['fitness']), cells, f_max))
    groups = sorted(set(keys))
    index = {k: i for i, k in enumerate(groups)}
    n_f = len(names)
    return TrainingSet(list(names), np.array(fx, dtype=float).reshape(-1, n_f), np.array(hands, dtype=np.int8),
                       np.array(cmds, dtype=float).reshape(-1, 4), np.array(saved, dtype=bool),
                       np.array([index[k] for k in keys], dtype=int), groups, family,
                       _restricted(log_episodes(rows, seed), groups))


def log_episodes(rows: Iterable[LogJson], seed: int) -> Dict[Key, int]:
    """Return the simulated episodes per situation of evaluation log rows of situation seed ``seed``.

    Every row was an episode (a lost worker's too: it was run), except one reused from a sibling
    experiment's log (:data:`mtmb_ros.experiment.runner.REUSED`), which was not simulated.
    """
    from mtmb_ros.experiment.runner import REUSED
    out: Dict[Key, int] = {}
    for r in rows:
        key = (int(seed), int(r['situation']))
        out[key] = out.get(key, 0) + (r.get('worker') != REUSED)
    return out


def _restricted(episodes: Mapping[Key, int], groups: Iterable[Key]) -> Dict[Key, int]:
    """Return ``episodes`` of the situations ``groups`` (those that have rows) alone."""
    return {k: int(episodes.get(k, 0)) for k in groups}


def from_grid_records(records: Sequence[GridRecord], grids: Mapping[str, np.ndarray],
                      feature_names: Sequence[str], family: str = 'talos') -> TrainingSet:
    """Build a set from dense-grid situations (``evaluation.test_grid`` records): a row per grid contact.

    Such labels are what D-Reflex trained on: every contact of a situation, not those a search chose to try.
    """
    fx, hands, cmds, saved, keys = [], [], [], [], []
    for r in records:
        key = (int(r['seed']), int(r['situation']))
        for h in HANDS:
            g = np.asarray(grids[h], dtype=float)
            ok = np.asarray(outcomes(r, h), dtype=bool)
            if ok.shape != (len(g),):
                raise ValueError(f'situation {key} has {ok.size} {h} outcomes for a grid of {len(g)}')
            c = np.full((len(g), 4), np.nan)
            c[:, :g.shape[1]] = g
            fx.append(np.broadcast_to(np.asarray(r['features'], dtype=float), (len(g), len(feature_names))))
            hands.append(np.full(len(g), HANDS.index(h), dtype=np.int8))
            cmds.append(c)
            saved.append(ok)
            keys.extend([key] * len(g))
    groups = sorted(set(keys))
    index = {k: i for i, k in enumerate(groups)}
    n_f = len(feature_names)
    return TrainingSet(list(feature_names), np.vstack(fx).reshape(-1, n_f) if fx else np.zeros((0, n_f)),
                       np.concatenate(hands) if hands else np.zeros(0, np.int8),
                       np.vstack(cmds) if cmds else np.zeros((0, 4)),
                       np.concatenate(saved) if saved else np.zeros(0, bool),
                       np.array([index[k] for k in keys], dtype=int), groups, family,
                       dict(Counter(keys)))      # one episode a grid contact


def merge(sets: Sequence[TrainingSet]) -> TrainingSet:
    """Concatenate sets of the same features; a situation in several sets is one group."""
    if not sets:
        raise ValueError('no training rows')
    names = sets[0].feature_names
    if any(s.feature_names != names for s in sets):
        raise ValueError('the training sets have different features')
    groups = sorted({k for s in sets for k in s.groups})
    index = {k: i for i, k in enumerate(groups)}
    group = [np.array([index[s.groups[g]] for g in s.group], dtype=int) for s in sets]
    episodes: Dict[Key, int] = {}
    for s in sets:
        for k, v in s.episodes.items():
            episodes[k] = episodes.get(k, 0) + v
    return TrainingSet(list(names), np.vstack([s.features for s in sets]), np.concatenate([s.hands for s in sets]),
                       np.vstack([s.command for s in sets]), np.concatenate([s.saved for s in sets]),
                       np.concatenate(group), groups, sets[0].family, episodes)


def from_folders(folders: Sequence[str], config: Optional['Config'] = None) -> TrainingSet:
    """Build a set from MTMB-MAP-Elites results folders (Talos or analytic, as their summary says).

    Talos postures at the fault are recomputed from each situation's parameters (a few seconds of simulation
    per situation, :func:`mtmb_ros.experiment.dataset.export`).
    """
    from mtmb_ros.config import load_config
    cfg = config or load_config()
    families = {res.read_json(os.path.join(f, 'summary.json')).get('family', 'talos') for f in folders}
    if len(families) != 1:
        raise ValueError(f'the folders mix families: {sorted(families)}')
    if families == {'analytic'}:
        return merge([_analytic_folder(f, cfg) for f in folders])
    from mtmb_ros.experiment import dataset
    with tempfile.TemporaryDirectory() as tmp:
        path = os.path.join(tmp, 'dataset.npz')
        dataset.export(folders, path, posture=True, config=cfg)
        arrays, meta = dataset.load(path)
    ts = from_dataset(arrays, meta)
    # The dataset does not say which rows were reused: the logs do.
    counts: Dict[Key, int] = {}
    for f in folders:
        seed = int(res.read_json(os.path.join(f, 'summary.json')).get('situation_seed') or 0)
        for k, v in log_episodes(res.read_log(os.path.join(f, res.LOG)), seed).items():
            counts[k] = counts.get(k, 0) + v
    ts.episodes = _restricted(counts, ts.groups)
    return ts


def from_dataset(arrays: Mapping[str, np.ndarray], meta: 'DatasetMeta') -> TrainingSet:
    """Build a set from an exported Talos dataset (:mod:`mtmb_ros.experiment.dataset`)."""
    names = feat.talos_names(meta['joint_names'])
    x = np.hstack([arrays['posture_q'], arrays['posture_base'], arrays['wall']])
    seeds = np.array([e['situation_seed'] or 0 for e in meta['experiments']], dtype=int)[arrays['experiment']]
    timeout = meta['statuses'].index('worker_timeout')
    keep = np.isfinite(x).all(axis=1) & (arrays['status'] != timeout)
    has_cell = arrays['cell'][:, 0] != np.iinfo(np.int32).min
    saved = (arrays['fitness'] >= float(meta['f_max']) - 1e-9) & has_cell
    keys = [(int(s), int(i)) for s, i in zip(seeds[keep], arrays['situation'][keep])]
    groups = sorted(set(keys))
    index = {k: i for i, k in enumerate(groups)}
    return TrainingSet(names, x[keep], arrays['hands'][keep].astype(np.int8), arrays['command'][keep],
                       saved[keep], np.array([index[k] for k in keys], dtype=int), groups, 'talos')


def _analytic_folder(folder: str, cfg: 'Config') -> TrainingSet:
    from mtmb_ros.experiment.evaluators import analytic_family
    summary = res.read_json(os.path.join(folder, 'summary.json'))
    seed = int(summary.get('situation_seed') or 0)
    sits = res.read_json(os.path.join(folder, 'situations.json'))
    fam_cfg = _with_experiment(cfg, situations=max(1, len(sits)), situation_seed=seed)
    fam = analytic_family(fam_cfg)
    return _from_rows(res.read_log(os.path.join(folder, res.LOG)), lambda k: feat.analytic_features(fam, k[1]),
                      seed, feat.ANALYTIC_NAMES, fam_cfg.analytic.f_max, 'analytic')


def _with_experiment(cfg: 'Config', **experiment: int) -> 'Config':
    from mtmb_ros.config import config_from_dict
    raw = dict(cfg.raw)
    raw['experiment'] = {**dict(raw.get('experiment') or {}), **experiment}
    return config_from_dict(raw)


def solution_commands(ts: TrainingSet, hands: str) -> np.ndarray:
    """Return the distinct commands of ``hands`` that saved a training situation."""
    d = 2 if hands == 'right' else 4
    idx = ts.rows(hands)
    c = ts.command[idx[ts.saved[idx]], :d]
    return np.unique(np.round(c, 9), axis=0) if len(c) else np.zeros((0, d))


def most_frequent(ts: TrainingSet, hands: str, cell: float = 0.2) -> Optional[Tuple[Tuple[float, ...], int]]:
    """Return the contact most often saving in training and the number of situations it saved, or None.

    Commands are binned in ``cell`` (m) squares per hand; the bin that saved the most distinct situations wins
    (ties: the lower bin), and its contact is the mean of its saving commands.
    """
    d = 2 if hands == 'right' else 4
    idx = ts.rows(hands)
    idx = idx[ts.saved[idx]]
    if not len(idx):
        return None
    bins = np.floor(ts.command[idx, :d] / cell).astype(int)
    per: Dict[Tuple[int, ...], set] = {}
    for b, grp in zip(map(tuple, bins), ts.group[idx]):
        per.setdefault(b, set()).add(int(grp))
    best = min(per, key=lambda b: (-len(per[b]), b))
    rows = idx[(bins == np.array(best)).all(axis=1)]
    return tuple(float(v) for v in ts.command[rows, :d].mean(axis=0)), len(per[best])
