"""Learning-curve points of the reflex: nested prefixes of the training situations, by share or by episode budget.

A point trains on the first ``n`` training situations in the training set's group order (sorted by situation
seed, then id), and reports the simulated episodes behind those rows (:attr:`TrainingSet.episodes`: an
MTMB-MAP-Elites evaluation or a dense-grid contact one each, a reused log row none). The validation grids'
episodes are in no point: bench/policy.py adds them to its ``training_cost_episodes`` only. With episode
budgets, points of training sets of different kinds (dense grids, archives, both) are at equal cost; a set of
both kinds takes its situations in turns (:func:`interleave`), so that every budget has some of each.
"""

import math
from typing import List, NotRequired, Optional, Sequence, Tuple, TypedDict

import numpy as np

from mtmb_ros.reflex.data import TrainingSet

#: What a point's ``train_episodes`` counts (written beside the learning curve in policy.json).
COUNTS = ("train_episodes of a point: the simulated episodes behind its training rows (an MTMB-MAP-Elites "
          "evaluation or a dense-grid contact one each, an evaluation reused from a sibling experiment's log none); "
          "the validation grids' episodes are not in it (training_cost_episodes adds them), and the top-level "
          "train_episodes counts every evaluation of the training experiments, reused ones included")


class TrainingPoint(TypedDict):
    """A learning-curve point: the first ``train_situations`` situations, and their simulated episodes.

    A point at an episode budget (:func:`budget_points`) has the budget, and whether the situations reach it.
    """

    train_situations: int
    train_episodes: int
    budget: NotRequired[int]
    budget_reached: NotRequired[bool]


class LogFit(TypedDict):
    """A line of a share (percent) against log2 of a size (:func:`log_fit`), and the size where it reaches a goal."""

    points_per_doubling: float
    goal_pct: float
    size_at_goal: Optional[int]     # None: the line does not rise


def group_episodes(ts: TrainingSet, groups: Sequence[int]) -> List[int]:
    """Return the simulated episodes of each of the group indices ``groups`` of ``ts``, in that order."""
    return [int(ts.episodes.get(ts.groups[g], 0)) for g in groups]


def share_points(episodes: Sequence[int], k: int) -> List[TrainingPoint]:
    """Return the points of shares 1/k .. k/k of the situations whose episodes are ``episodes`` (in order).

    Each is ``{'train_situations': n, 'train_episodes': e}``, by increasing ``n`` (equal sizes merged).
    """
    sizes = sorted({max(1, round(len(episodes) * j / k)) for j in range(1, k + 1)})
    return [{'train_situations': n, 'train_episodes': int(sum(episodes[:n]))} for n in sizes]


def budget_points(episodes: Sequence[int], budgets: Sequence[int]) -> Tuple[List[TrainingPoint], List[int]]:
    """Return the points at episode budgets ``budgets`` (increasing), and the budgets below one situation.

    A budget's point is the longest prefix of the situations whose episodes (``episodes``, in order) sum to at
    most the budget. ``budget_reached`` is False when the budget exceeds all the episodes: that point has them
    all. A budget smaller than the first situation's episodes has no training row and no point.
    """
    total = np.cumsum(np.asarray(episodes, dtype=np.int64))
    points: List[TrainingPoint] = []
    below: List[int] = []
    for b in sorted(set(int(v) for v in budgets)):
        n = int(np.searchsorted(total, b, side='right'))       # prefix sums never decrease
        if n == 0:
            below.append(b)
            continue
        points.append({'train_situations': n, 'train_episodes': int(total[n - 1]), 'budget': b,
                       'budget_reached': bool(total[-1] >= b)})
    return points, below


def curve_points(ts: TrainingSet, groups: Sequence[int], k: int,
                 budgets: Optional[Sequence[int]] = None) -> Tuple[List[TrainingPoint], List[int]]:
    """Return the learning-curve points of ``ts`` over ``groups`` (in order), and the budgets with no point.

    With ``budgets``, the points are at those episode budgets (:func:`budget_points`); else at the shares
    1/k .. k/k of the situations (:func:`share_points`).
    """
    eps = group_episodes(ts, groups)
    if budgets:
        return budget_points(eps, budgets)
    return share_points(eps, k), []


def interleave(orders: Sequence[Sequence[int]]) -> List[int]:
    """Return the groups of ``orders`` taken in turns (one of each order in round, until all are taken).

    The order of a training set of two kinds (dense grids and archives): its prefixes mix them at every size.
    """
    out: List[int] = []
    for k in range(max((len(o) for o in orders), default=0)):
        out += [int(o[k]) for o in orders if k < len(o)]
    return out


def log_fit(sizes: Sequence[float], pct: Sequence[float], goal: float) -> Optional[LogFit]:
    """Return the least-squares line of ``pct`` against log2(``sizes``) and where it reaches ``goal``.

    ``{'points_per_doubling', 'goal_pct', 'size_at_goal'}``; None with fewer than 3 distinct sizes;
    ``size_at_goal`` None when the line does not rise (a rough extrapolation: learning curves bend).
    """
    xs = sorted(set(float(v) for v in sizes))
    if len(xs) < 3:
        return None
    x = np.log2(np.asarray(sizes, dtype=float))
    slope, intercept = np.polyfit(x, np.asarray(pct, dtype=float), 1)
    at = 2.0 ** ((goal - intercept) / slope) if slope > 0 else None
    return {'points_per_doubling': round(float(slope), 1), 'goal_pct': goal,
            'size_at_goal': int(math.ceil(at)) if at is not None else None}
