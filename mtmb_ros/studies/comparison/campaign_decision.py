"""The decision rule of a comparison campaign and what it reads: solution cells, a bootstrap ratio, transfer.

doc/reproduction.md ("The decision rule") fixes the rule before the runs: MTMB-MAP-Elites against random
search on % tasks solved (T), solutions per solved task (S) and solution cells summed over the tasks (C).
:func:`decide` applies it to a rule set's comparison. :func:`bootstrap_ratio` is the interval of the S ratio
over situations (both tasks of a situation resampled together). :func:`transfer` reads, from the logged parents
of MTMB-MAP-Elites' children, how often a child's parents come from other situations than its own task and how
often such children are solutions, against random search's solution density on the child's task.
"""

import os
from typing import Dict, List, Literal, Mapping, Optional, Sequence, Tuple

import numpy as np

from mtmb_ros.experiment import results as res
from . import stats as comparison
from .documents import BootstrapRatio, Decision, Transfer, TransferKind

#: How a child's parents relate to its situation: all from other situations, one of them, none.
Kind = Literal['both_other', 'one_other', 'same']
KINDS: Tuple[Kind, Kind, Kind] = ('both_other', 'one_other', 'same')
HAND_SETS = 2           # tasks 2s and 2s + 1 are situation s's right-hand and both-hands tasks (make_tasks)
ALPHA = 0.05
RATIO_GOAL = 1.5        # "about twice": at least 1.5x


def s_of(counts: np.ndarray) -> List[Optional[float]]:
    """Solutions per solved task of each run (rows of runs x tasks solution cells); None if it solved none."""
    solved = counts > 0
    return [float(r[s].sum() / s.sum()) if s.any() else None for r, s in zip(counts, solved)]


def s_ratio(a: np.ndarray, b: np.ndarray) -> Optional[float]:
    """Mean S over ``a``'s runs over mean S over ``b``'s (None if either solved nothing)."""
    sa = [v for v in s_of(a) if v is not None]
    sb = [v for v in s_of(b) if v is not None]
    if not sa or not sb or not np.mean(sb):
        return None
    return float(np.mean(sa) / np.mean(sb))


def bootstrap_ratio(a: np.ndarray, b: np.ndarray, resamples: int = 10_000, seed: int = 0,
                    level: float = 0.95) -> BootstrapRatio:
    """Return the S ratio of ``a`` to ``b`` (runs x tasks) and its percentile interval over resampled situations."""
    situations = a.shape[1] // HAND_SETS
    rng = np.random.default_rng(seed)
    # A resample is a count of draws per situation: a run's S on it is (w . cells) / (w . solved tasks).
    w = rng.multinomial(situations, np.full(situations, 1.0 / situations), size=resamples).astype(float)

    def mean_s(c: np.ndarray) -> np.ndarray:
        per = c.reshape(c.shape[0], situations, HAND_SETS)
        num, den = w @ per.sum(axis=2).T, w @ (per > 0).sum(axis=2).T      # resamples x runs
        with np.errstate(invalid='ignore', divide='ignore'):
            s = np.where(den > 0, num / np.where(den > 0, den, 1), np.nan)
        ok = ~np.isnan(s)
        return np.where(ok.any(axis=1), np.nansum(s, axis=1) / np.maximum(ok.sum(axis=1), 1), np.nan)

    sa, sb = mean_s(np.asarray(a, dtype=float)), mean_s(np.asarray(b, dtype=float))
    ok = ~np.isnan(sa) & ~np.isnan(sb) & (sb > 0)
    ratios = sa[ok] / sb[ok]
    lo, hi = np.quantile(ratios, [(1 - level) / 2, (1 + level) / 2]) if ratios.size else (None, None)
    return {'ratio': s_ratio(a, b), 'low': None if lo is None else float(lo), 'high': None if hi is None else float(hi),
            'level': level, 'resamples': resamples, 'defined': int(ratios.size), 'seed': seed}


def decide(cmp: comparison.Comparison, counts: Mapping[str, np.ndarray], ref: str = 'mtmb',
           base: str = 'random') -> Optional[Decision]:
    """Apply the decision rule to a rule set's comparison (``counts``: algorithm -> runs x tasks cells)."""
    if ref not in counts or base not in counts:
        return None
    algs = cmp['algorithms']
    t = comparison.mann_whitney(algs[ref]['tasks_solved_pct'], algs[base]['tasks_solved_pct'])
    s = comparison.mann_whitney(algs[ref]['solutions_per_solved_task'], algs[base]['solutions_per_solved_task'])
    c_ref, c_base = counts[ref].sum(axis=1).tolist(), counts[base].sum(axis=1).tolist()
    c = comparison.mann_whitney(c_ref, c_base)
    boot = bootstrap_ratio(counts[ref], counts[base])

    def higher(test: comparison.MannWhitney, x: Sequence[Optional[float]], y: Sequence[Optional[float]]) -> bool:
        xs, ys = [v for v in x if v is not None], [v for v in y if v is not None]
        return bool(test['p'] is not None and test['p'] < ALPHA and xs and ys and np.mean(xs) > np.mean(ys))

    t_up = higher(t, algs[ref]['tasks_solved_pct'], algs[base]['tasks_solved_pct'])
    t_down = higher(t, algs[base]['tasks_solved_pct'], algs[ref]['tasks_solved_pct'])
    s_down = higher(s, algs[base]['solutions_per_solved_task'], algs[ref]['solutions_per_solved_task'])
    s_up = boot['low'] is not None and boot['low'] > 1.0
    c_up = higher(c, c_ref, c_base)
    ratio = boot['ratio'] or 0.0
    t_dir = np.mean(algs[ref]['tasks_solved_pct']) > np.mean(algs[base]['tasks_solved_pct'])
    if t_down or s_down:
        verdict = 'rejected'            # random search significantly ahead on a metric of the paper
    elif not (t_up or s_up):
        verdict = 'partial' if c_up else 'rejected'
    elif t_up and s_up and ratio >= RATIO_GOAL:
        verdict = 'supported'
    else:
        verdict = 'partial'
    reasons = [f'T {"higher" if t_up else "lower" if t_down else "not different"} (p {_p(t)})',
               f'S ratio {ratio:.2f} [{_f(boot["low"])}, {_f(boot["high"])}]'
               + (' above 1' if s_up else ' not above 1') + (' and below 1.5' if s_up and ratio < RATIO_GOAL else ''),
               f'C {np.mean(c_ref):.1f} against {np.mean(c_base):.1f} (p {_p(c)})']
    if not t_up and t_dir and not t_down:
        reasons.append('T higher in direction only')
    return {'verdict': verdict, 'reasons': reasons, 'tasks_solved': t, 'solutions_per_solved_task': s,
            'solution_cells': {'values': {ref: c_ref, base: c_base}, 'test': c}, 's_ratio': boot}


def _p(test: comparison.MannWhitney) -> str:
    return '-' if test['p'] is None else f'{test["p"]:.3g}'


def _f(x: Optional[float]) -> str:
    return '-' if x is None else f'{x:.2f}'


def transfer(folders: Sequence[str], density: Sequence[Optional[float]], f_max: float) -> Transfer:
    """From MTMB-MAP-Elites' logs: children whose parents come from other situations, and their solution rate.

    A child's expected rate is random search's solution density on the child's task; the observed rate of the
    cross-situation children is compared with the mean of their expected rates. Rows without logged parents
    (logs written before parents were logged) are left out and counted.
    """
    kinds: Dict[Kind, Dict[str, float]] = {k: {'children': 0, 'solutions': 0, 'expected': 0.0} for k in KINDS}
    unlogged = 0
    for f in folders:
        rows = res.read_log(os.path.join(f, res.LOG))
        task_situation = {int(r['task']): int(r['situation']) for r in rows}
        for r in rows:
            if r.get('origin') != 'variation':
                continue
            if 'parents' not in r:
                unlogged += 1
                continue
            own = int(r['situation'])
            other = sum(task_situation.get(int(p['task']), int(p['task']) // HAND_SETS) != own for p in r['parents'])
            k: Kind = 'both_other' if other == len(r['parents']) else 'one_other' if other else 'same'
            d = density[int(r['task'])]
            kinds[k]['children'] += 1
            kinds[k]['solutions'] += int(r.get('cells') is not None and r['fitness'] >= f_max - 1e-9)
            kinds[k]['expected'] += 0.0 if d is None else d
    total = int(sum(v['children'] for v in kinds.values()))

    def kind(v: Dict[str, float]) -> TransferKind:
        n = v['children']
        return {'children': int(n), 'share': n / total if total else None,
                'solution_rate': v['solutions'] / n if n else None,
                'random_density': v['expected'] / n if n else None}
    return {'children': total, 'without_parents': unlogged, 'both_other': kind(kinds['both_other']),
            'one_other': kind(kinds['one_other']), 'same': kind(kinds['same'])}
