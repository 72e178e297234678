"""One worker against N, seed by seed: the comparison of ``bench/ask_ahead.py`` and ``bench/optimizer_throughput.py``.

Both run the same seeds of MTMB-MAP-Elites on the analytic family with one evaluation out at a time and with N,
and compare the experiments' metrics with exact two-sided Mann-Whitney tests (:mod:`..comparison.stats`).
"""

import os
from typing import Dict, List, Mapping, Sequence, TypedDict

from mtmb_ros.studies.comparison import stats

#: The metrics compared, as an experiment's summary (or its log's recount) gives them.
METRICS = ('tasks_solved_pct', 'solutions_per_solved_task', 'qd_score', 'elites')
#: The metric values of each worker count (its str), one per seed, in seed order.
Values = Dict[str, Dict[str, List[float]]]


class OneAgainstN(TypedDict):
    """The statistics of each worker count's metrics and the tests of one against the other."""

    statistics: Dict[str, Dict[str, stats.Described]]      # worker count -> metric -> over the seeds
    tests: Dict[str, stats.MannWhitney]                     # metric -> the test


def collect(runs: Mapping[str, Sequence[Mapping[str, float]]]) -> Values:
    """Return the metric values of each worker count from its runs' metrics ({count: [metrics of a seed]})."""
    return {n: {m: [r[m] for r in got] for m in METRICS} for n, got in runs.items()}


def compare(values: Values, one: str, many: str) -> OneAgainstN:
    """Return the statistics of every worker count's metrics and the tests of ``one`` against ``many``."""
    return {'statistics': {n: {m: stats.describe(v[m]) for m in METRICS} for n, v in values.items()},
            'tests': {m: stats.mann_whitney(values[one][m], values[many][m]) for m in METRICS}}


def table(compared: OneAgainstN, one: str, many: str) -> List[str]:
    """Return the printed lines: per metric, the median and quartiles of both, and the test's p."""
    lines = []
    for m in METRICS:
        a, b = compared['statistics'][one][m], compared['statistics'][many][m]
        lines.append(f"{m:28s} {one}: {a['median']:9.2f} [{a['q25']:.2f}, {a['q75']:.2f}]   {many}: "
                     f"{b['median']:9.2f} [{b['q25']:.2f}, {b['q75']:.2f}]   p = {compared['tests'][m]['p']:.3f}")
    return lines


def publish_line(folder: str, name: str, line: str) -> None:
    """Write the bench's JSON line as ``folder/name`` (the folder made if needed)."""
    os.makedirs(folder, exist_ok=True)
    with open(os.path.join(folder, name), 'w') as f:
        f.write(line + '\n')
