"""Training the reflex model: the classifier and view chosen per hand set, on what the policy does with them.

:func:`train` picks the classifier (gradient boosting, an MLP, logistic regression) and the view
(:mod:`.views`) per hand set on dense-grid validation situations when it has them (:mod:`.grid_validation`:
:func:`grid_scores`), else by grouped cross-validation (:func:`validate`, folds of whole situations): the share
of validation situations whose best-scored evaluated command saved them (:func:`top1`; the log loss breaks
ties). A hand set whose rows are all of one class gets a constant model (its prior). It returns the
:class:`.model.ReflexModel` the policy uses.
"""

from dataclasses import dataclass
import time
from typing import Callable, Dict, Optional, Sequence, Tuple

import numpy as np

from . import reach, robust, views as vw
from .data import HANDS, solution_commands, TrainingSet
from .estimators import Classifier, Constant, ESTIMATORS, fit as _fit
from .grid_validation import best as grid_best, best_rule, GridValidation, hand_rule_scores, HAND_RULES, policy_score
from .meta import CvScore, ExtraMeta, HandMeta, ModelMeta, PolicyScore, TrainedOn, Validation
from .model import checked_smoothing, one_thread, ReflexModel


@dataclass(frozen=True)
class TrainOptions:
    """How :func:`train` fits and uses the classifiers: seeds averaged, smoothing, candidates and hand rule."""

    ensemble: int                   # classifier seeds averaged (estimators.Ensemble)
    smoothing: Dict[str, float]     # metres per hand set (robust.scores)
    solutions: bool                 # the training solutions are candidates too (without validation grids)
    hand_rule: Optional[str]        # forced, or None: chosen on the validation grids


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
             seed: int = 0, views: Optional[Sequence[str]] = None) -> Dict[str, CvScore]:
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
    out: Dict[str, CvScore] = {}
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


def best(scores: Dict[str, CvScore]) -> str:
    """Return the ``view/estimator`` key of the best validation score: the highest top1, then the lowest log loss."""
    return min(scores, key=lambda k: (-(scores[k]['top1'] or 0.0), scores[k]['log_loss'] or 0.0, k))


def train(ts: TrainingSet, grids: Dict[str, np.ndarray], estimator: Optional[str] = None, folds: int = 5,
          seed: int = 0, extra_meta: Optional[ExtraMeta] = None, view: Optional[str] = None,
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
    sigmas: Optional[Dict[str, float]] = None
    try:
        sigmas = checked_smoothing(smoothing)
    except ValueError:
        pass
    if sigmas is None or ensemble < 1:
        raise ValueError(f'ensemble must be >= 1 and smoothing metres >= 0, got {ensemble} and '
                         f'{smoothing if sigmas is None else sigmas}')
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
                      TrainOptions(ensemble, sigmas, solutions, hand_rule))


def grid_scores(ts: TrainingSet, hands: str, gv: GridValidation, names: Sequence[str] = ESTIMATORS,
                views: Optional[Sequence[str]] = None, seed: int = 0, ensemble: int = 1,
                sigma: float = 0.0) -> Tuple[Dict[str, PolicyScore], Dict[str, Classifier]]:
    """Fit each estimator on each view of every row of ``hands``; score its policy on ``gv``'s grids.

    Returns ``({'view/estimator': policy score}, {'view/estimator': fitted classifier})``
    (:func:`.grid_validation.policy_score`); ``sigma`` > 0 ranks a grid by its :mod:`.robust` scores.
    """
    idx = ts.rows(hands)
    y = ts.saved[idx].astype(int)
    grid, n = gv.grids[hands], len(gv)
    hw = [reach.hands_on_wall(f, ts.feature_names) for f in gv.features] if any(
        v.startswith('reach') for v in views or vw.available(ts.feature_names)) else [None] * n
    scores: Dict[str, PolicyScore] = {}
    fitted: Dict[str, Classifier] = {}
    for view in views or vw.available(ts.feature_names):
        train_x = view_inputs(ts, hands, idx, view)
        for name in names:
            key = f'{view}/{name}'
            fitted[key] = _fit(name, train_x, y, seed, ensemble)
            p = np.array([robust.scores(_probability(fitted[key], view, f, h, ts.feature_names), grid, sigma,
                                        grid.min(axis=0), grid.max(axis=0)) for f, h in zip(gv.features, hw)])
            scores[key] = policy_score(p, gv.saved[hands])
    return scores, fitted


def _probability(est: Classifier, view: str, features: np.ndarray, hands_on_wall: Optional[np.ndarray],
                 names: Sequence[str]) -> Callable[[np.ndarray], np.ndarray]:
    """Return P(saved) of commands in one situation, for a classifier of ``view``."""
    hw = hands_on_wall if view.startswith('reach') else None
    return lambda c: np.asarray(est.predict_proba(vw.inputs(view, features, c, names, hw))[:, 1], dtype=float)


def _train(ts: TrainingSet, grids: Dict[str, np.ndarray], estimator: Optional[str], folds: int, seed: int,
           extra_meta: Optional[ExtraMeta], view: Optional[str], gv: Optional[GridValidation],
           opts: TrainOptions) -> ReflexModel:
    t0 = time.perf_counter()
    estimators: Dict[str, Classifier] = {}
    candidates: Dict[str, np.ndarray] = {}
    views: Dict[str, str] = {}
    per_hand: Dict[str, HandMeta] = {}
    for hands in HANDS:
        idx = ts.rows(hands)
        y = ts.saved[idx].astype(int)
        scores: Validation = {}
        fitted: Dict[str, Classifier] = {}
        names, only = [estimator] if estimator else ESTIMATORS, [view] if view else None
        key, how = f'{view}/{estimator}', 'forced'      # a choice over a forced name keeps that name
        if gv is not None and (estimator is None or view is None) and len(np.unique(y)) > 1:
            on_grids, fitted = grid_scores(ts, hands, gv, names, only, seed, opts.ensemble, opts.smoothing[hands])
            scores, key, how = on_grids, grid_best(on_grids), 'grid validation'
        elif estimator is None or view is None:
            crossed = validate(ts, hands, names=names, folds=folds, seed=seed, views=only)
            key = best(crossed) if crossed else f"{view or 'situation'}/{estimator or 'hgb'}"
            scores, how = crossed, 'grouped cross-validation'
        chosen, name = key.split('/')
        views[hands] = chosen
        estimators[hands] = fitted[key] if key in fitted else _fit(name, view_inputs(ts, hands, idx, chosen), y, seed,
                                                                   opts.ensemble)
        sols = solution_commands(ts, hands)
        grid = np.asarray(grids[hands], dtype=float).reshape(-1, sols.shape[1])
        candidates[hands] = np.vstack([grid, sols]) if len(sols) and gv is None and opts.solutions else grid
        per_hand[hands] = {
            'estimator': 'constant' if isinstance(estimators[hands], Constant) else name, 'view': chosen,
            'rows': int(len(idx)), 'saved_rows': int(y.sum()),
            'situations': int(len(np.unique(ts.group[idx]))),
            'situations_saved': int(len(np.unique(ts.group[idx][y == 1]))),
            'validation': scores, 'selected_by': how,
            'candidates': int(len(candidates[hands])), 'grid_candidates': int(len(grid))}
    meta = _meta(ts, per_hand, round(time.perf_counter() - t0, 2), gv, extra_meta or {}, opts)
    m = ReflexModel(list(ts.feature_names), estimators, candidates, meta, views, smoothing=opts.smoothing)
    if opts.hand_rule is not None:
        m.hand_rule = opts.hand_rule
        meta['hand_rule'] = {'chosen': m.hand_rule, 'validation': 'forced'}
    elif gv is not None:        # which contact to offer first, chosen on the validation grids too
        p = {h: np.array([m.scores(x, h, gv.grids[h]) for x in gv.features]) for h in HANDS}
        rules = hand_rule_scores(p, gv.saved)
        m.hand_rule = best_rule(rules)
        meta['hand_rule'] = {'chosen': m.hand_rule, 'validation': rules}
    return m


def _meta(ts: TrainingSet, per_hand: Dict[str, HandMeta], seconds: float, gv: Optional[GridValidation],
          extra: ExtraMeta, opts: TrainOptions) -> ModelMeta:
    """Return the metadata of a model trained on ``ts`` (the hand rule is added by :func:`_train`)."""
    head: TrainedOn = {'family': ts.family, 'rows': len(ts), 'situations': len(ts.situations()),
                       'situation_keys': [list(ts.groups[g]) for g in ts.situations()], 'hands': per_hand,
                       'trained_at': time.strftime('%Y-%m-%dT%H:%M:%SZ', time.gmtime()), 'train_seconds': seconds}
    if gv is None:
        return {**head, **extra, 'ensemble': opts.ensemble, 'smoothing': opts.smoothing}
    return {**head, 'grid_validation': {'situations': len(gv), 'episodes': gv.episodes}, **extra,
            'ensemble': opts.ensemble, 'smoothing': opts.smoothing}
