"""The reflex model: P(saved | situation features, hand set, command), and the policy that uses it.

One classifier per hand set (a right-hand command has 2 values, a both-hands one 4) over the inputs of a
*view* (:mod:`.views`: the situation features and the command, the command alone, or the command and how far
it is from where the hands are on the wall). :func:`train` picks the classifier (gradient boosting, an MLP,
logistic regression) and the view on what the policy does with it: on dense-grid validation situations when it
has them (:mod:`.grid_validation`), else by grouped cross-validation (folds of whole situations): the share of
validation situations whose best-scored evaluated command saved them (``top1``; the log loss breaks ties). A
hand set whose rows are all of one class gets a constant model (its prior).

The policy (:meth:`ReflexModel.select`) scores candidate commands (a dense grid over the command space and
the commands that saved a training situation) and returns the best right-hand and the best both-hands
contact with their predicted probabilities.

The model file is a joblib pickle (load only files you trust: unpickling runs code) holding the estimators,
the candidates and the training metadata, with the format, scikit-learn and numpy versions it was written
with; :func:`load_model` refuses another format or scikit-learn release. The metadata is also written beside
it as ``<file>.json``.
"""

from dataclasses import dataclass, field
import json
import os
import platform
import time
from typing import Any, Callable, Dict, List, Optional, Sequence, Tuple

import numpy as np
from numpy.typing import ArrayLike

from . import features as feat
from . import reach, robust, views as vw
from .data import HANDS, solution_commands, TrainingSet
from .estimators import Constant, ESTIMATORS, fit as _fit, make_estimator  # noqa: F401 (the model's names)
from .grid_validation import best as grid_best, best_rule, GridValidation, hand_rule_scores, HAND_RULES, policy_score

FORMAT = 'mtmb_ros reflex model 3'


class ModelFileError(ValueError):
    """A model file that cannot be used (missing, unreadable, another format or library version)."""


@dataclass
class Choice:
    """A contact of one hand set and its predicted probability of saving the robot."""

    hands: str
    command: Tuple[float, ...]
    probability: float


@dataclass
class Selection:
    """What the policy answers: the best right-hand and both-hands contacts, and which of the two to use."""

    right: Choice
    both: Choice
    rule: str = 'probability'

    @property
    def best(self) -> Choice:
        """Return the contact of the model's hand rule (:data:`.grid_validation.HAND_RULES`).

        'probability': the more probable one (the right hand on a tie: one hand is simpler); or one hand set.
        """
        if self.rule in HANDS:
            return self.right if self.rule == 'right' else self.both
        return self.both if self.both.probability > self.right.probability else self.right


@dataclass
class ReflexModel:
    """A trained reflex: per hand set a classifier, its view and its candidate commands, with the training metadata."""

    feature_names: List[str]
    estimators: Dict[str, Any]
    candidates: Dict[str, np.ndarray]
    meta: Dict[str, Any] = field(default_factory=dict)
    views: Dict[str, str] = field(default_factory=lambda: {h: 'situation' for h in HANDS})
    hand_rule: str = 'probability'
    smoothing: Dict[str, float] = field(default_factory=lambda: {h: 0.0 for h in HANDS})

    def probabilities(self, features: ArrayLike, hands: str, commands: ArrayLike) -> np.ndarray:
        """Return P(saved) of each command (rows of ``commands``) of ``hands`` in the situation ``features``."""
        x = feat.check(features, self.feature_names)
        d = 2 if hands == 'right' else 4
        c = np.asarray(commands, dtype=float).reshape(-1, d)
        view = self.views[hands]
        hw = reach.hands_on_wall(x, self.feature_names) if view.startswith('reach') else None
        inputs = vw.inputs(view, x, c, self.feature_names, hw)
        return np.asarray(self.estimators[hands].predict_proba(inputs)[:, 1], dtype=float)

    def scores(self, features: ArrayLike, hands: str, commands: ArrayLike) -> np.ndarray:
        """Return what the policy ranks commands of ``hands`` by: P(saved), averaged over a neighbourhood.

        The neighbourhood is :mod:`.robust`'s, of ``smoothing[hands]`` metres (0: the probability itself),
        within the range of the model's candidates.
        """
        c = np.asarray(commands, dtype=float).reshape(-1, 2 if hands == 'right' else 4)
        box = self.candidates[hands]
        return robust.scores(lambda pts: self.probabilities(features, hands, pts), c,
                             float(self.smoothing.get(hands, 0.0)), box.min(axis=0), box.max(axis=0))

    def choose(self, features: ArrayLike, hands: str, candidates: Optional[ArrayLike] = None) -> Choice:
        """Return the candidate of ``hands`` with the highest score (the model's candidates by default).

        Its probability is that score: with smoothing, the mean P(saved) around the contact.
        """
        c = self.candidates[hands] if candidates is None else np.asarray(candidates, dtype=float)
        p = self.scores(features, hands, c)
        k = int(np.argmax(p))
        return Choice(hands, tuple(float(v) for v in c[k]), float(p[k]))

    def select(self, features: ArrayLike, candidates: Optional[Dict[str, ArrayLike]] = None) -> Selection:
        """Return the best right-hand and both-hands contacts for the situation ``features``."""
        candidates = candidates or {}
        right, both = (self.choose(features, h, candidates.get(h)) for h in HANDS)
        return Selection(right, both, self.hand_rule)

    # -- file ------------------------------------------------------------------------------------------
    def save(self, path: str) -> None:
        """Write the model file ``path`` and its metadata ``path + '.json'``."""
        import joblib
        import sklearn
        payload = {'format': FORMAT, 'versions': versions(sklearn.__version__),
                   'feature_names': list(self.feature_names), 'estimators': self.estimators,
                   'candidates': {h: np.asarray(c, dtype=float) for h, c in self.candidates.items()},
                   'views': dict(self.views), 'hand_rule': self.hand_rule, 'smoothing': dict(self.smoothing),
                   'meta': self.meta}
        os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
        tmp = path + '.tmp'
        joblib.dump(payload, tmp, compress=3)
        os.replace(tmp, path)
        with open(path + '.json', 'w') as f:
            json.dump({'format': FORMAT, 'versions': payload['versions'], 'feature_names': self.feature_names,
                       'candidates': {h: len(c) for h, c in self.candidates.items()}, 'views': self.views,
                       'hand_rule': self.hand_rule, 'smoothing': self.smoothing, 'meta': self.meta},
                      f, indent=1, default=_jsonable)


def versions(sklearn_version: str) -> Dict[str, str]:
    """Return the library versions a model file records."""
    return {'scikit-learn': sklearn_version, 'numpy': np.__version__, 'python': platform.python_version()}


def load_model(path: str) -> ReflexModel:
    """Load a model file; raise :class:`ModelFileError` saying why it cannot be used."""
    import joblib
    import sklearn
    if not path:
        raise ModelFileError('no model file given')
    if not os.path.isfile(path):
        raise ModelFileError(f'model file {path!r} does not exist')
    try:
        payload = joblib.load(path)
    except Exception as e:     # noqa: B902 (a corrupt pickle can raise anything; the caller gets one error)
        raise ModelFileError(f'model file {path!r} is unreadable ({type(e).__name__}: {e})') from None
    if not isinstance(payload, dict) or payload.get('format') != FORMAT:
        got = payload.get('format') if isinstance(payload, dict) else type(payload).__name__
        raise ModelFileError(f'model file {path!r} has format {got!r}, expected {FORMAT!r}')
    written = str((payload.get('versions') or {}).get('scikit-learn', '?'))
    # Estimators pickled by another scikit-learn release may load and predict wrongly: same major.minor only.
    if written.split('.')[:2] != sklearn.__version__.split('.')[:2]:
        raise ModelFileError(f'model file {path!r} was written with scikit-learn {written}, this is '
                             f'{sklearn.__version__}: retrain it')
    est, cand, views = payload.get('estimators') or {}, payload.get('candidates') or {}, payload.get('views') or {}
    missing = [h for h in HANDS if h not in est or h not in cand or views.get(h) not in vw.VIEWS]
    if missing:
        raise ModelFileError(f'model file {path!r} has no model for {", ".join(missing)}')
    rule = payload.get('hand_rule', 'probability')       # files written before the rule was chosen: the old one
    if rule not in HAND_RULES:
        raise ModelFileError(f'model file {path!r} has hand rule {rule!r}; known: {", ".join(HAND_RULES)}')
    try:
        smoothing = checked_smoothing(payload.get('smoothing'))
    except ValueError:
        raise ModelFileError(f'model file {path!r} has smoothing {payload.get("smoothing")!r}; expected metres >= 0 '
                             'per hand set') from None
    return ReflexModel(list(payload.get('feature_names') or ()), est,
                       {h: np.asarray(c, dtype=float) for h, c in cand.items()},
                       dict(payload.get('meta') or {}), {h: str(views[h]) for h in HANDS}, rule, smoothing)


def checked_smoothing(smoothing: Any) -> Dict[str, float]:
    """Return the smoothing sigma (m) of each hand set (0 where missing); raise ValueError unless all are >= 0."""
    try:
        out = {h: float((smoothing or {}).get(h, 0.0)) for h in HANDS}
    except (TypeError, ValueError, AttributeError):
        raise ValueError(f'smoothing must map hand sets to metres, got {smoothing!r}') from None
    if not all(np.isfinite(v) and v >= 0 for v in out.values()):
        raise ValueError(f'smoothing must be metres >= 0, got {smoothing!r}')
    return out


def _jsonable(o: Any) -> Any:
    if isinstance(o, np.generic):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    return str(o)


# -- training ----------------------------------------------------------------------------------------------
def view_inputs(ts: TrainingSet, hands: str, idx: np.ndarray, view: str) -> np.ndarray:
    """Return the inputs of ``view`` for rows ``idx`` of ``hands`` (the hands' wall positions once per situation)."""
    d = 2 if hands == 'right' else 4
    hw = None
    if view.startswith('reach'):
        groups, first = np.unique(ts.group[idx], return_index=True)
        per = {int(g): reach.hands_on_wall(ts.features[idx[k]], ts.feature_names) for g, k in zip(groups, first)}
        hw = np.array([per[int(g)] for g in ts.group[idx]]).reshape(-1, 4)
    return vw.inputs(view, ts.features[idx], ts.command[idx, :d], ts.feature_names, hw)


def top1(y: np.ndarray, p: np.ndarray, groups: np.ndarray) -> Optional[float]:
    """Return the share of the groups with a saved row whose highest-``p`` row is saved (None: no such group).

    It is what the policy does with a model, on the commands a validation situation evaluated: pick the best.
    """
    hits = n = 0
    for g in np.unique(groups):
        m = groups == g
        if y[m].any():
            n += 1
            hits += int(y[m][int(np.argmax(p[m]))])
    return hits / n if n else None


def validate(ts: TrainingSet, hands: str, names: Sequence[str] = ESTIMATORS, folds: int = 5,
             seed: int = 0, views: Optional[Sequence[str]] = None) -> Dict[str, Dict[str, Optional[float]]]:
    """Cross-validate each estimator on each view of the rows of ``hands``, in folds of whole situations.

    Returns ``{'view/estimator': {'top1': .., 'log_loss': .., 'auc': ..}}`` over the pooled out-of-fold
    predictions (``top1``: :func:`top1`); ``views`` None: every view the features allow. Empty when there
    are fewer than two situations or one class.
    """
    from sklearn.metrics import log_loss, roc_auc_score
    from sklearn.model_selection import GroupKFold
    idx = ts.rows(hands)
    y, g = ts.saved[idx].astype(int), ts.group[idx]
    n_groups = len(np.unique(g))
    if n_groups < 2 or len(np.unique(y)) < 2:
        return {}
    out: Dict[str, Dict[str, Optional[float]]] = {}
    splits = list(GroupKFold(n_splits=min(folds, n_groups)).split(idx, y, g))
    for view in views or vw.available(ts.feature_names):
        x = view_inputs(ts, hands, idx, view)
        for name in names:
            p = np.zeros(len(y))
            for tr, te in splits:
                p[te] = _fit(name, x[tr], y[tr], seed).predict_proba(x[te])[:, 1]
            p = np.clip(p, 1e-6, 1 - 1e-6)
            out[f'{view}/{name}'] = {'top1': top1(y, p, g), 'log_loss': float(log_loss(y, p, labels=[0, 1])),
                                     'auc': float(roc_auc_score(y, p))}
    return out


def best(scores: Dict[str, Dict[str, Optional[float]]]) -> str:
    """Return the ``view/estimator`` key of the best validation score: the highest top1, then the lowest log loss."""
    return min(scores, key=lambda k: (-(scores[k]['top1'] or 0.0), scores[k]['log_loss'] or 0.0, k))


def train(ts: TrainingSet, grids: Dict[str, np.ndarray], estimator: Optional[str] = None, folds: int = 5,
          seed: int = 0, extra_meta: Optional[Dict[str, Any]] = None, view: Optional[str] = None,
          grid_validation: Optional[GridValidation] = None, ensemble: int = 1,
          smoothing: Optional[Dict[str, float]] = None, solutions: bool = True,
          hand_rule: Optional[str] = None) -> ReflexModel:
    """Train a reflex on ``ts``; its candidates are ``grids[hands]`` plus the training solutions (``solutions``).

    ``estimator`` and ``view`` None are chosen per hand set by grouped cross-validation (see :func:`validate`
    and :func:`best`), or, given ``grid_validation``, by what the policy saves on its situations
    (:mod:`.grid_validation`); the candidates are then the validation grids alone, so that the policy is the one
    validated. A name forces either. ``ensemble`` > 1 averages that many classifier seeds
    (:class:`.estimators.Ensemble`); ``smoothing`` (metres per hand set) makes the policy rank contacts by
    :mod:`.robust`'s neighbourhood score, in validation as in use. ``hand_rule`` (:data:`HAND_RULES`) forces
    the contact offered first; None chooses it on ``grid_validation``, or is 'probability' without it.
    Fitting uses one thread (:func:`one_thread`).
    """
    try:
        smoothing, ok = checked_smoothing(smoothing), ensemble >= 1
    except ValueError:
        ok = False
    if not ok:
        raise ValueError(f'ensemble must be >= 1 and smoothing metres >= 0, got {ensemble} and {smoothing}')
    if hand_rule is not None and hand_rule not in HAND_RULES:
        raise ValueError(f'hand rule {hand_rule!r} is not one of {", ".join(HAND_RULES)}')
    if view is not None and view not in vw.available(ts.feature_names):
        raise ValueError(f'view {view!r} is not available with these features; '
                         f'available: {", ".join(vw.available(ts.feature_names))}')
    if grid_validation is not None:
        if grid_validation.features.shape[1] != len(ts.feature_names):
            raise ValueError(f'grid validation has {grid_validation.features.shape[1]} features, the training set '
                             f'{len(ts.feature_names)}')
        grids = grid_validation.grids
    with one_thread():
        return _train(ts, grids, estimator, folds, seed, extra_meta, view, grid_validation,
                      {'ensemble': ensemble, 'smoothing': smoothing, 'solutions': solutions, 'hand_rule': hand_rule})


def grid_scores(ts: TrainingSet, hands: str, gv: GridValidation, names: Sequence[str] = ESTIMATORS,
                views: Optional[Sequence[str]] = None, seed: int = 0, ensemble: int = 1,
                sigma: float = 0.0) -> Tuple[Dict[str, Any], Dict[str, Any]]:
    """Fit each estimator on each view of every row of ``hands``; score its policy on ``gv``'s grids.

    Returns ``({'view/estimator': policy score}, {'view/estimator': fitted classifier})``
    (:func:`.grid_validation.policy_score`); ``sigma`` > 0 ranks a grid by its :mod:`.robust` scores.
    """
    idx = ts.rows(hands)
    y = ts.saved[idx].astype(int)
    grid, n = gv.grids[hands], len(gv)
    hw = [reach.hands_on_wall(f, ts.feature_names) for f in gv.features] if any(
        v.startswith('reach') for v in views or vw.available(ts.feature_names)) else [None] * n
    scores: Dict[str, Dict[str, Any]] = {}
    fitted: Dict[str, Any] = {}
    for view in views or vw.available(ts.feature_names):
        train_x = view_inputs(ts, hands, idx, view)
        for name in names:
            key = f'{view}/{name}'
            fitted[key] = _fit(name, train_x, y, seed, ensemble)
            p = np.array([robust.scores(_probability(fitted[key], view, f, h, ts.feature_names), grid, sigma,
                                        grid.min(axis=0), grid.max(axis=0)) for f, h in zip(gv.features, hw)])
            scores[key] = policy_score(p, gv.saved[hands])
    return scores, fitted


def _probability(est: Any, view: str, features: np.ndarray, hands_on_wall: Optional[np.ndarray],
                 names: Sequence[str]) -> Callable[[np.ndarray], np.ndarray]:
    """Return P(saved) of commands in one situation, for a classifier of ``view``."""
    hw = hands_on_wall if view.startswith('reach') else None
    return lambda c: np.asarray(est.predict_proba(vw.inputs(view, features, c, names, hw))[:, 1], dtype=float)


def one_thread() -> Any:
    """Limit scikit-learn's OpenMP and BLAS pools to one thread; return the limit (a context manager).

    On these small sets a team of threads gives nothing, and on a machine whose cores are busy its threads
    spin waiting for each other: one ``select`` of a gradient-boosting model cost about 1 s of CPU with the
    default team there, 2 ms with one thread. threadpoolctl only sees the libraries loaded when it is called,
    so scikit-learn's OpenMP runtime is loaded first.
    """
    import sklearn.ensemble  # noqa: F401 (loads the OpenMP runtime that the limit must see)
    from threadpoolctl import threadpool_limits
    return threadpool_limits(limits=1)


def _train(ts: TrainingSet, grids: Dict[str, np.ndarray], estimator: Optional[str], folds: int, seed: int,
           extra_meta: Optional[Dict[str, Any]], view: Optional[str], gv: Optional[GridValidation],
           opts: Dict[str, Any]) -> ReflexModel:
    t0 = time.perf_counter()
    estimators: Dict[str, Any] = {}
    candidates: Dict[str, np.ndarray] = {}
    views: Dict[str, str] = {}
    per_hand: Dict[str, Any] = {}
    for hands in HANDS:
        idx = ts.rows(hands)
        y = ts.saved[idx].astype(int)
        scores: Dict[str, Dict[str, Any]] = {}
        fitted: Dict[str, Any] = {}
        names, only = [estimator] if estimator else ESTIMATORS, [view] if view else None
        key, how = f'{view}/{estimator}', 'forced'      # a choice over a forced name keeps that name
        if gv is not None and (estimator is None or view is None) and len(np.unique(y)) > 1:
            scores, fitted = grid_scores(ts, hands, gv, names, only, seed, opts['ensemble'], opts['smoothing'][hands])
            key, how = grid_best(scores), 'grid validation'
        elif estimator is None or view is None:
            scores = validate(ts, hands, names=names, folds=folds, seed=seed, views=only)
            key = best(scores) if scores else f"{view or 'situation'}/{estimator or 'hgb'}"
            how = 'grouped cross-validation'
        chosen, name = key.split('/')
        views[hands] = chosen
        estimators[hands] = fitted[key] if key in fitted else _fit(name, view_inputs(ts, hands, idx, chosen), y, seed,
                                                                   opts['ensemble'])
        sols = solution_commands(ts, hands)
        grid = np.asarray(grids[hands], dtype=float).reshape(-1, sols.shape[1])
        candidates[hands] = np.vstack([grid, sols]) if len(sols) and gv is None and opts['solutions'] else grid
        per_hand[hands] = {
            'estimator': 'constant' if isinstance(estimators[hands], Constant) else name, 'view': chosen,
            'rows': int(len(idx)), 'saved_rows': int(y.sum()),
            'situations': int(len(np.unique(ts.group[idx]))),
            'situations_saved': int(len(np.unique(ts.group[idx][y == 1]))),
            'validation': scores, 'selected_by': how,
            'candidates': int(len(candidates[hands])), 'grid_candidates': int(len(grid))}
    meta = {'family': ts.family, 'rows': len(ts), 'situations': len(ts.situations()),
            'situation_keys': [list(ts.groups[g]) for g in ts.situations()], 'hands': per_hand,
            'trained_at': time.strftime('%Y-%m-%dT%H:%M:%SZ', time.gmtime()),
            'train_seconds': round(time.perf_counter() - t0, 2),
            **({'grid_validation': {'situations': len(gv), 'episodes': gv.episodes}} if gv is not None else {}),
            **(extra_meta or {})}
    meta['ensemble'], meta['smoothing'] = opts['ensemble'], opts['smoothing']
    m = ReflexModel(list(ts.feature_names), estimators, candidates, meta, views, smoothing=opts['smoothing'])
    if opts['hand_rule'] is not None:
        m.hand_rule = opts['hand_rule']
        meta['hand_rule'] = {'chosen': m.hand_rule, 'validation': 'forced'}
    elif gv is not None:        # which contact to offer first, chosen on the validation grids too
        p = {h: np.array([m.scores(x, h, gv.grids[h]) for x in gv.features]) for h in HANDS}
        rules = hand_rule_scores(p, gv.saved)
        m.hand_rule = best_rule(rules)
        meta['hand_rule'] = {'chosen': m.hand_rule, 'validation': rules}
    return m
