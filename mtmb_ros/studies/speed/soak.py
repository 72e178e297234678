"""What ``bench/soak.py`` reports of its samples: each process's memory growth, descriptors and threads.

A sample is (evaluations, running, {process: RSS in kB}, {process: (file descriptors, threads)}), taken once a
second; only those taken while evaluating count (``running``: the final write imports matplotlib, tens of MB,
and is not the run's growth). The growth is from the first sample after the warm-up to the last one.
"""

from typing import Dict, List, Sequence, Tuple, TypedDict

Sample = Tuple[int, bool, Dict[str, int], Dict[str, Tuple[int, int]]]


class SoakSummary(TypedDict):
    """The growth from the first running sample after the warm-up to the last one (:func:`summarize`)."""

    sampled_from_to: List[int]              # the two samples' evaluations
    rss_growth_pct: Dict[str, float]
    rss_mb: Dict[str, List[float]]          # process -> [at the start, at the end]
    fds: Dict[str, List[int]]               # process -> [at the start, at the end, minimum, maximum]
    threads: Dict[str, List[int]]


def summarize(samples: Sequence[Sample], warmup: int) -> SoakSummary:
    """Return the growth of each process from the first running sample at ``warmup`` evaluations to the last.

    Keys: ``sampled_from_to`` (the two samples' evaluations), ``rss_growth_pct``, ``rss_mb`` (at both), and per
    process ``fds`` and ``threads``: [at the start, at the end, the minimum and maximum over the samples between].
    Raises StopIteration when no running sample reached ``warmup`` evaluations.
    """
    running = [(n, m, h) for n, ok, m, h in samples if ok]
    n_start, start, handles_start = next((n, m, h) for n, m, h in running if n >= warmup)
    n_end, end, handles_end = running[-1]
    # File descriptors and threads: their range over the samples after the warm-up (flat: one value each).
    after = [h for n, _m, h in running if n >= n_start]
    handles = {k: {'fds': sorted({h[k][0] for h in after if k in h}),
                   'threads': sorted({h[k][1] for h in after if k in h})} for k in handles_start}
    growth = {k: round(100.0 * (end[k] - start[k]) / start[k], 2) for k in start if start[k] and end.get(k)}
    return {'sampled_from_to': [n_start, n_end], 'rss_growth_pct': growth,
            'rss_mb': {k: [round(start[k] / 1024, 1), round(end[k] / 1024, 1)] for k in start},
            'fds': {k: [handles_start[k][0], handles_end[k][0], min(v['fds']), max(v['fds'])]
                    for k, v in handles.items()},
            'threads': {k: [handles_start[k][1], handles_end[k][1], min(v['threads']), max(v['threads'])]
                        for k, v in handles.items()}}


def table(summary: SoakSummary) -> List[str]:
    """Return the printed table: per process, its RSS at both samples and the growth."""
    n_start, n_end = summary['sampled_from_to']
    lines = [f'{"process":<24} {"RSS at " + str(n_start):>14} {"RSS at " + str(n_end):>12} {"growth":>8}']
    for k, (start, end) in summary['rss_mb'].items():
        lines.append(f'{k:<24} {start:>11.1f} MB {end:>9.1f} MB {summary["rss_growth_pct"].get(k, 0.0):>7.2f}%')
    return lines
