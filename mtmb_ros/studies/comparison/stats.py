"""A comparison of algorithms over replications: per-algorithm statistics, Mann-Whitney U tests, the report.

Input: each algorithm's experiment folders (one per replication, each with its ``summary.json``). Output: the
dictionary written as ``comparison.json`` and the Markdown of ``comparison.md``. The two metrics are the
paper's: % of tasks solved and solutions per solved task (undefined, ``None``, for a replication that solved
nothing; left out of its statistics and tests). Tests are two-sided Mann-Whitney U tests of the first algorithm
(MTMB-MAP-Elites) against each other one, exact over all permutations when the samples are small (ties
included), which is what a handful of replications needs; the report states the smallest p-value the sample
sizes allow, so that a reader sees what can be concluded at all.
"""

import math
import os
from typing import (Any, Dict, Iterator, List, Literal, Mapping, MutableMapping, Optional, Sequence, Set, Tuple,
                    TypedDict)

import numpy as np

from mtmb_ros.experiment import results as res
from mtmb_ros.experiment.log_row import LogJson
from mtmb_ros.experiment.summary import Summary
from mtmb_ros.qd.registry import titles

#: A metric of the paper, as a summary names it.
Metric = Literal['tasks_solved_pct', 'solutions_per_solved_task']
METRICS: Tuple[Metric, Metric] = ('tasks_solved_pct', 'solutions_per_solved_task')
METRIC_NAMES = {'tasks_solved_pct': '% tasks solved', 'solutions_per_solved_task': 'solutions per solved task'}


class Described(TypedDict):
    """A metric over runs (:func:`describe`): n, mean, std (ddof 1), median and quartiles (None without values)."""

    n: int
    mean: Optional[float]
    std: Optional[float]
    median: Optional[float]
    q25: Optional[float]
    q75: Optional[float]


class MannWhitney(TypedDict):
    """A two-sided Mann-Whitney U test (:func:`mann_whitney`): sample sizes, a's U, p, method, the smallest p."""

    n: List[int]
    u: Optional[float]
    p: Optional[float]
    method: Optional[str]
    smallest_p: float


class ReplicationValues(TypedDict):
    """Both metrics, one value per run (solutions per solved task None for a run that solved no task)."""

    tasks_solved_pct: List[float]
    solutions_per_solved_task: List[Optional[float]]


class AlgorithmRow(ReplicationValues):
    """An algorithm's runs in a comparison: its values, folders, statistics per metric, counts per run."""

    folders: List[str]
    statistics: Dict[str, Described]                # metric -> its statistics
    evaluations: List[int]
    states: List[Optional[str]]
    solved_tasks: List[int]                         # tasks solved by some run
    mean_episode_wall_time: List[float]


class Comparison(TypedDict):
    """What :func:`compare` returns: the runs' shared setup, each algorithm's row and the tests."""

    tasks: int
    budget: int
    evaluations_per_task: int
    situation_seed: Optional[int]
    family: Optional[str]
    replications: int
    reference: str
    algorithms: Dict[str, AlgorithmRow]
    tests: Dict[str, Dict[str, MannWhitney]]        # metric -> other algorithm -> the reference against it


class Recount(TypedDict):
    """Both metrics recounted from an experiment's log (:func:`recount`)."""

    evaluations: int
    tasks_solved: int
    tasks_solved_pct: float
    solutions: int
    solutions_per_solved_task: float
    solved_tasks: List[int]


class Names(MutableMapping[str, str]):
    """The display name of each algorithm: the ``title`` of its registered class, and the labels added here."""

    def __init__(self) -> None:
        self.extra: Dict[str, str] = {}

    def _all(self) -> Dict[str, str]:
        return {**titles(), **self.extra}

    def __getitem__(self, key: str) -> str:
        return self._all()[key]

    def __setitem__(self, key: str, value: str) -> None:
        self.extra[key] = value

    def __delitem__(self, key: str) -> None:
        del self.extra[key]

    def __iter__(self) -> Iterator[str]:
        return iter(self._all())

    def __len__(self) -> int:
        return len(self._all())


NAMES = Names()
# The paper's Fig. 2 / text: mean and std of % solved, then of solutions per solved task (200 tasks, 25 reps).
PAPER = {'mtmb': (67.8, 3.7, 10.2, 0.8), 'random': (47.0, 2.8, 4.9, 0.4), 'grid': (57.9, 4.3, 3.4, 0.3),
         'taskwise': (47.1, 2.6, 4.9, 0.4)}
# Exact permutation tests up to this many arrangements (C(n1 + n2, n1)); above it, scipy's default method.
EXACT_LIMIT = 200_000


def replication_values(summaries: Sequence[Summary]) -> ReplicationValues:
    """Both metrics, one value per replication (``None``: no task solved, so no solutions per solved task)."""
    return {'tasks_solved_pct': [float(s['tasks_solved_pct']) for s in summaries],
            'solutions_per_solved_task': [float(s['solutions_per_solved_task']) if s['tasks_solved'] else None
                                          for s in summaries]}


def describe(values: Sequence[Optional[float]]) -> Described:
    """n, mean, std (ddof 1), median and 25 / 75% quantiles of the defined values."""
    v = np.array([x for x in values if x is not None], dtype=float)
    if v.size == 0:
        return {'n': 0, 'mean': None, 'std': None, 'median': None, 'q25': None, 'q75': None}
    q25, med, q75 = np.percentile(v, [25, 50, 75])
    return {'n': int(v.size), 'mean': float(v.mean()), 'std': float(v.std(ddof=1)) if v.size > 1 else 0.0,
            'median': float(med), 'q25': float(q25), 'q75': float(q75)}


def smallest_p(n1: int, n2: int) -> float:
    """Return the smallest two-sided p-value a Mann-Whitney U test can reach with n1 and n2 values (no ties)."""
    return min(1.0, 2.0 / math.comb(n1 + n2, n1)) if n1 and n2 else 1.0


def mann_whitney(a: Sequence[Optional[float]], b: Sequence[Optional[float]]) -> MannWhitney:
    """Two-sided Mann-Whitney U test of ``a`` against ``b`` (undefined values dropped).

    ``u`` is a's U statistic (how often a value of a beats one of b, ties counting half); ``p`` is None when a
    sample is empty. Small samples get the exact permutation distribution (correct with ties, unlike the normal
    approximation); ``smallest_p`` is what these sample sizes allow at best.
    """
    from scipy import stats
    x = [float(v) for v in a if v is not None]
    y = [float(v) for v in b if v is not None]
    out: MannWhitney = {'n': [len(x), len(y)], 'u': None, 'p': None, 'method': None,
                        'smallest_p': smallest_p(len(x), len(y))}
    if not x or not y:
        return out
    if min(len(x), len(y)) < 2:
        method: Any = 'exact'         # scipy's permutation test needs two values a side; no tie correction here
        out['method'] = 'exact'
    elif math.comb(len(x) + len(y), len(x)) <= EXACT_LIMIT:
        method = stats.PermutationMethod(n_resamples=np.inf)
        out['method'] = 'exact permutation'
    else:
        method = 'auto'
        out['method'] = 'scipy auto'
    r = stats.mannwhitneyu(x, y, alternative='two-sided', method=method)
    out['u'], out['p'] = float(r.statistic), float(r.pvalue)
    return out


def compare(folders: Mapping[str, Sequence[str]], reference: str = 'mtmb') -> Comparison:
    """Statistics per algorithm and the tests of ``reference`` against every other algorithm.

    ``folders``: algorithm -> its experiment folders (one per replication). Returns ``{"algorithms": {a:
    {metric: [values], "folders", "statistics", ...}}, "tests": {metric: {other: test}}}`` plus what every
    summary shares (tasks, budget).
    """
    algorithms: Dict[str, AlgorithmRow] = {}
    first: Optional[Summary] = None
    for a, fs in folders.items():
        sums: List[Summary] = [res.read_json(os.path.join(f, 'summary.json')) for f in fs]
        first = first or sums[0]
        values = replication_values(sums)
        algorithms[a] = {**values, 'folders': [os.path.basename(f) for f in fs],
                         'statistics': {m: describe(values[m]) for m in METRICS},
                         'evaluations': [int(s['evaluations']) for s in sums],
                         'states': [s.get('state') for s in sums],
                         'solved_tasks': sorted({int(t['task']) for s in sums for t in s['per_task']
                                                 if t['solutions']}),
                         'mean_episode_wall_time': [float(s['mean_episode_wall_time']) for s in sums]}
    tests: Dict[str, Dict[str, MannWhitney]] = {m: {} for m in METRICS}
    if reference in algorithms:
        for other in algorithms:
            if other != reference:
                for m in METRICS:
                    tests[m][other] = mann_whitney(algorithms[reference][m], algorithms[other][m])
    assert first is not None, 'no experiment folders'
    return {'tasks': int(first['tasks']), 'budget': int(first['budget']),
            'evaluations_per_task': int(first['budget']) // int(first['tasks']),
            'situation_seed': first.get('situation_seed'), 'family': first.get('family'),
            'replications': min(len(fs) for fs in folders.values()), 'reference': reference,
            'algorithms': algorithms, 'tests': tests}


def _fmt(x: Optional[float], digits: int) -> str:
    return '-' if x is None else f'{x:.{digits}f}'


def cell_text(st: Described, digits: int) -> str:
    """Return a described metric as 'mean +- std; median [25%, 75%]' ('-' with no values)."""
    if not st['n']:
        return '-'
    return (f'{_fmt(st["mean"], digits)} +- {_fmt(st["std"], digits)}; {_fmt(st["median"], digits)} '
            f'[{_fmt(st["q25"], digits)}, {_fmt(st["q75"], digits)}]')


def p_text(test: Optional[MannWhitney]) -> str:
    """Return a test's p-value to 3 significant digits ('-' when undefined)."""
    if not test or test['p'] is None:
        return '-'
    return f'{test["p"]:.3g}'


def table(cmp: Comparison) -> List[str]:
    """Return the Markdown table: per algorithm, both metrics as mean +- std; median [25%, 75%], the p-values."""
    ref = cmp['reference']
    lines = ['| algorithm | runs | % tasks solved | p vs ' + NAMES.get(ref, ref) + ' | solutions per solved task '
             '| p vs ' + NAMES.get(ref, ref) + ' | paper: % solved | paper: solutions |',
             '| --- | --- | --- | --- | --- | --- | --- | --- |']
    for a, row in cmp['algorithms'].items():
        st = row['statistics']
        p = PAPER.get(a)
        paper = f'{p[0]:.1f} +- {p[1]:.1f} | {p[2]:.1f} +- {p[3]:.1f}' if p else '- | -'
        sol = cell_text(st['solutions_per_solved_task'], 2)
        if st['solutions_per_solved_task']['n'] < len(row['folders']):
            sol += f' ({st["solutions_per_solved_task"]["n"]} runs with a solved task)'
        lines.append(f'| {NAMES.get(a, a)} | {len(row["folders"])} | {cell_text(st["tasks_solved_pct"], 1)} | '
                     f'{"" if a == ref else p_text(cmp["tests"]["tasks_solved_pct"].get(a))} | {sol} | '
                     f'{"" if a == ref else p_text(cmp["tests"]["solutions_per_solved_task"].get(a))} | {paper} |')
    return lines


def conclusion(cmp: Comparison, alpha: float = 0.05) -> str:
    """Say what the tests can and cannot show with these replications (computed, not written for one result)."""
    ref = cmp['reference']
    tests = [(m, o, t) for m, by in cmp['tests'].items() for o, t in by.items()]
    if not tests:
        return 'No test: one algorithm only.'
    best = min(t['smallest_p'] for _, _, t in tests)
    sig = [(m, o, t) for m, o, t in tests if t['p'] is not None and t['p'] < alpha]
    counts = {a: len(r['folders']) for a, r in (cmp.get('algorithms') or {}).items()}
    over = (f'{cmp["replications"]} replications per algorithm' if len(set(counts.values())) <= 1 else
            'replications ' + ', '.join(f'{NAMES.get(a, a)} {n}' for a, n in counts.items()))
    text = [f'Two-sided Mann-Whitney U tests of {NAMES.get(ref, ref)} against each baseline, over {over} '
            '(exact permutation p-values).']
    if best >= alpha:
        text.append(f'With this many replications the smallest p-value any outcome can give is {best:.3g}: no '
                    f'difference can be significant at {alpha:g}, however large it is. The table describes these '
                    f'runs; it cannot confirm or refute the paper\'s claim. Replications needed for a '
                    f'p below {alpha:g} to be possible at all: {min_replications(alpha)} per algorithm '
                    f'(the paper ran 25).')
    elif sig:
        text.append('Significant at ' + f'{alpha:g}: ' + '; '.join(
            f'{METRIC_NAMES[m]} against {NAMES.get(o, o)} (p = {t["p"]:.3g})' for m, o, t in sig) + '.')
    else:
        text.append(f'No difference is significant at {alpha:g}.')
    if best < alpha:
        small = sorted({o for _, o, t in tests if t['smallest_p'] >= alpha})
        if small:
            text.append('Against ' + ', '.join(NAMES.get(o, o) for o in small) + ' no p below '
                        f'{alpha:g} is attainable with these replications (a deterministic baseline runs once).')
    return ' '.join(text)


def min_replications(alpha: float = 0.05) -> int:
    """Return the fewest replications per algorithm for which a two-sided p below ``alpha`` is attainable."""
    n = 1
    while smallest_p(n, n) >= alpha:
        n += 1
    return n


def recount(rows: Sequence[LogJson], tasks: int, f_max: float) -> Recount:
    """Recount both metrics from an experiment's log rows alone (what a reader of a published log can check).

    A solution is an archive cell (a pair of cells for both hands) holding an elite of fitness ``f_max``: the
    number of distinct cells of a task that some evaluation reached with fitness ``f_max``, whatever came first
    (an elite is replaced only by a better one, and nothing beats ``f_max``).
    """
    cells: Dict[int, Set[Tuple[int, ...]]] = {t: set() for t in range(tasks)}
    for r in rows:
        c = r.get('cells')
        if c is not None and r['fitness'] >= f_max - 1e-9:
            cells[int(r['task'])].add(tuple(c))
    solved = [t for t, c in cells.items() if c]
    n_sol = sum(len(c) for c in cells.values())
    return {'evaluations': len(rows), 'tasks_solved': len(solved), 'tasks_solved_pct': 100.0 * len(solved) / tasks,
            'solutions': n_sol, 'solutions_per_solved_task': n_sol / len(solved) if solved else 0.0,
            'solved_tasks': solved}
