"""The figures that README.md and doc/ quote from a published file are that file's figures.

``FIGURES`` is the table to edit when a published file changes: one row per sentence (or table row) of a page,
``(page, pattern, published file, values)``. ``pattern`` is a regular expression that must match the page
exactly once; each of its groups is one figure, and ``values`` gives, per group, where the file holds it: a
dotted path into the JSON (list indices are integers, negative ones count from the end) or a function of the
loaded JSON. A figure matches when the file's value rounded to the figure's printed decimals is the printed
figure (thousands separators allowed); a group that is not a number must equal the value as text.
"""

import json
import os
import re
from statistics import mean
from typing import Any, Callable, Dict, Sequence, Tuple, Union

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
PUB = 'results/published'
CMP = f'{PUB}/comparison/comparison-none.json'
PT = f'{PUB}/paper_task/comparison-arm_spheres.json'           # the headline: the paper's task
PT_STABLE = f'{PUB}/paper_task/stability-arm_spheres.json'
COST = f'{PUB}/speed/episode_cost.json'
CURVE = f'{PUB}/reflex/curves-both.json'
LAST = 'points.-1.seeds.0.measures'      # the served model: the mixed set's largest budget, seed 0

Value = Union[str, Callable[[Any], Any]]


def stat(alg: str, metric: str, field: str = 'mean', hands: str = '') -> str:
    """Return the path of one algorithm's statistic (of one hand set's tasks with ``hands``)."""
    base = f'per_task.by_hands.{hands}.' if hands else ''
    return f'{base}statistics.{alg}.{metric}.{field}' if hands else f'algorithms.{alg}.statistics.{metric}.{field}'


def test_p(alg: str, metric: str, hands: str = '') -> str:
    """Return the path of the Mann-Whitney p of MTMB-MAP-Elites against ``alg``."""
    return (f'per_task.by_hands.{hands}.' if hands else '') + f'tests.{metric}.{alg}.p'


test_p.__test__ = False     # type: ignore[attr-defined]  # a helper, not a test

SOLVED, SOLS = 'tasks_solved_pct', 'solutions_per_solved_task'


def headline_row(label: str, alg: str, p: bool = True) -> Tuple[str, str, str, Sequence[Value]]:
    """Return the FIGURES row of one algorithm of README's headline table: mean +- std (p), and the paper's."""
    num = r'([\d.]+)'
    pv = f' {num} ' if p else ' '
    pattern = (rf'\| {re.escape(label)} \| {num} \+- {num} \|{pv}\| {num} \+- {num} \|{pv}'
               rf'\| {num} \+- {num} \| {num} \+- {num} \|')
    solved = (stat(alg, SOLVED), stat(alg, SOLVED, 'std')) + ((test_p(alg, SOLVED),) if p else ())
    sols = (stat(alg, SOLS), stat(alg, SOLS, 'std')) + ((test_p(alg, SOLS),) if p else ())
    return 'README.md', pattern, PT, solved + sols + tuple(f'paper.{alg}.{i}' for i in range(4))


def core_s(cost: Dict[str, Any]) -> float:
    """Return the core-seconds of an episode of ``bench/episode_cost.py`` (the default side)."""
    return 1.0 / cost['episodes_per_core_s']


def hours(provenance: Dict[str, Any]) -> float:
    """Return the wall hours of every run of a provenance file."""
    return sum(r['elapsed_s'] for r in provenance['runs']) / 3600.0


def late_falls(stability: Dict[str, Any]) -> Tuple[int, int]:
    """Return the distinct re-run solutions that fell before the stability time, and how many were re-run."""
    runs = stability['episodes']
    return sum(d['fitness'] < stability['stability_time'] - 1e-9 for d in runs), len(runs)


def fell(stability: Dict[str, Any]) -> Tuple[float, float]:
    """Return the least and the largest share (%) of re-run solutions that fell, over the algorithms."""
    shares = [100.0 * v['share_fell'] for v in stability['by_label'].values()]
    return min(shares), max(shares)


FIGURES = [
    headline_row('MTMB-MAP-Elites', 'mtmb', p=False),
    headline_row('Random search', 'random'),
    headline_row('Task-wise MAP-Elites', 'taskwise'),
    ('README.md', r'\| Grid search \(balanced, 1 run\) \| ([\d.]+) \| - \| ([\d.]+) \|', PT,
     (stat('grid', SOLVED), stat('grid', SOLS))),
    ('README.md', r"\| Grid search \(the paper's grids, 1 run\) \| ([\d.]+) \| - \| ([\d.]+) \|", PT,
     (stat('grid_paper', SOLVED), stat('grid_paper', SOLS))),
    ('README.md', r"finds ([\d.]+)x random search's solutions per solved task \(95% interval over situations "
     r"\[([\d.]+),\s+([\d.]+)\]; the paper ([\d.]+)x\)", PT,
     ('decision.s_ratio.ratio', 'decision.s_ratio.low', 'decision.s_ratio.high',
      lambda d: d['paper']['mtmb'][2] / d['paper']['random'][2])),
    ('README.md', r'more solution cells in every run \(([\d.]+) against ([\d.]+) over the (\d+) tasks, p =\s+'
     r'([\d.]+)\), but does not solve more tasks \(p = ([\d.]+)\)', PT,
     (lambda d: mean(d['decision']['solution_cells']['values']['mtmb']),
      lambda d: mean(d['decision']['solution_cells']['values']['random']), 'tasks',
      'decision.solution_cells.test.p', test_p('random', SOLVED))),
    ('README.md', r'\(([\d.]+) against ([\d.]+) solutions per solved task, p = ([\d.]+); ([\d.]+)% against '
     r'([\d.]+)% of\s+them solved, p = ([\d.]+)\)', PT,
     (stat('mtmb', SOLS, hands='both'), stat('random', SOLS, hands='both'), test_p('random', SOLS, 'both'),
      stat('mtmb', SOLVED, hands='both'), stat('random', SOLVED, hands='both'), test_p('random', SOLVED, 'both'))),
    ('README.md', r'\(([\d.]+)%, against ([\d.]+)% in the paper\)', PT, (stat('random', SOLVED), 'paper.random.0')),
    ('README.md', r'the lead was smaller: ([\d.]+)x under `none`', CMP,
     (lambda d: lookup(d, stat('mtmb', SOLS)) / lookup(d, stat('random', SOLS)),)),
    # Limits
    ('README.md', r'The comparison has ([\d,]+) tasks', PT, ('tasks',)),
    ('README.md', r'solutions per solved task \(p = ([\d.]+) against random\s+search\), not on tasks solved '
     r'\(p = ([\d.]+)\)', PT, (test_p('random', SOLS), test_p('random', SOLVED))),
    ('README.md', r'(\d+) of (\d+) solutions of the paper-task comparison \(([\d.]+)%\) fall', PT_STABLE,
     (lambda d: late_falls(d)[0], lambda d: late_falls(d)[1],
      lambda d: 100 * late_falls(d)[0] / late_falls(d)[1])),
    ('README.md', r'about ([\d,]+) h on 2 cores at the\s+([\d.]+) core-s an episode of '
     r'`results/published/speed/episode_cost-hard-e769673.json`', f'{PUB}/speed/episode_cost-hard-e769673.json',
     (lambda d: 2.5e6 * core_s(d) / 2 / 3600, core_s)),
    ('README.md', r'`comparison/provenance.json`\),\s+([\d.]+) h on 128 cores',
     f'{PUB}/speed/episode_cost-hard-e769673.json', (lambda d: 2.5e6 * core_s(d) / 128 / 3600,)),
    ('README.md', r"40-task campaign's ([\d,]+) took ([\d.]+) h on 2 processes, `comparison/provenance.json`",
     f'{PUB}/comparison/provenance.json', ('runs.-1.estimate_at_start.planned_episodes', hours)),
    ('README.md', r"fallers' hands slide a median ([\d.]+) m; with a noslip pass on top, none of (\d+) sampled",
     f'{PUB}/stability/paper_task-late-falls.json',
     ('summary.0.unstable.median_slide_m', 'summary.1.saved_at_f_max')),
    ('README.md', r'([\d.]+)-([\d.]+)% of a sample of ([\d,]+) solutions per algorithm did '
     r'\(`comparison/stability-none.json`\)', f'{PUB}/comparison/stability-none.json',
     (lambda d: fell(d)[0], lambda d: fell(d)[1], 'by_label.mtmb.rerun')),
    ('README.md', r'the 40-task comparison with the default of its creation\s+\(`([a-z_]+)` scaling',
     f'{PUB}/comparison/campaign.json', ('config.controller.qp_scaling',)),
    ('README.md', r'run ([\d.]+)x the episodes per core-second of that reference and agree with it on saved / not '
     r'saved\s+and on the cells for ([\d.]+)% of them, and on the status for ([\d.]+)%', COST,
     ('ratio', lambda d: 100 * min(d['saved_same'], d['cells_same']), lambda d: 100 * d['outcome_same'])),
    ('README.md', r'trained on ([\d,]+) episodes of dense grids', f'{PUB}/reflex/reflex-both.joblib.json',
     ('meta.rows',)),
    ('README.md', r'avoids\s+([\d.]+)% \((\d+) of (\d+), \[([\d.]+), ([\d.]+)\]\) of the falls', CURVE,
     tuple(f'{LAST}.dreflex.{k}' for k in ('pct', 'hits', 'avoidable', 'ci95.0', 'ci95.1'))),
    ('README.md', r'([\d.]+) held-out\s+situations', CURVE, ('heldout_situations',)),
    ('README.md', r'Of the falls any contact avoids it avoids ([\d.]+)%,\s+and its both-hands pick saves ([\d.]+)%',
     CURVE, ('points.-1.mean_pct.wider', 'points.-1.mean_pct.both')),
    # doc/benchmarks.md, config/ comments
    ('doc/benchmarks.md', r'the published 40-task campaign: ([\d.]+) h of wall time',
     f'{PUB}/comparison/provenance.json', (hours,)),
    ('doc/benchmarks.md', r'published: ([\d.]+) min \(the default\'s screen\), ([\d.]+) min \(its full grids',
     f'{PUB}/fidelity/', (lambda d: d['default-20x5-10x3.txt'], lambda d: d['default-20x21-10x4.txt'])),
    ('doc/benchmarks.md', r'the published 12-task run: ([\d.]+) min on 2 workers',
     f'{PUB}/reproduce125/provenance.json', (lambda d: 60 * hours(d),)),
    ('doc/benchmarks.md', r'published: ([\d.]+) min for ([\d,]+) episodes on (\d) workers',
     f'{PUB}/soak/soak-2000-w2-0811d10-20261220.json', (lambda d: d['wall_time_s'] / 60, 'episodes', 'workers')),
    ('config/comparison.yaml', r'The published campaign took ([\d.]+) h', f'{PUB}/comparison/provenance.json',
     (hours,)),
    ('config/paper.yaml', r'about ([\d,]+) h on 2 cores at the ([\d.]+) core-s an episode', COST,
     (lambda d: 2.5e6 * core_s(d) / 2 / 3600, core_s)),
    ('config/reproduce.yaml', r'the ([\d.]+) core-s an episode', COST, (core_s,)),
    ('config/reproduce125.yaml', r'took ([\d,]+) min of wall time on 2 workers',
     f'{PUB}/reproduce125/provenance.json', (lambda d: 60 * hours(d),)),
    ('Makefile', r'full grids took ([\d.]+) min on 2 cores and its screen\s+# ([\d.]+) min',
     f'{PUB}/fidelity/', (lambda d: d['default-20x21-10x4.txt'], lambda d: d['default-20x5-10x3.txt'])),
]


def load(path: str) -> Any:
    """Return a published JSON file; for a folder, each ``.txt`` bench output's ``minutes`` by file name."""
    full = os.path.join(ROOT, path)
    if os.path.isdir(full):
        minutes = {}
        for name in sorted(os.listdir(full)):
            if name.endswith('.txt'):
                found = re.findall(r'"minutes": ([\d.]+)', open(os.path.join(full, name)).read())
                if found:
                    minutes[name] = float(found[-1])
        return minutes
    with open(full) as f:
        return json.load(f)


def lookup(data: Any, path: Value) -> Any:
    """Return the value at a dotted path (or of a function) in loaded JSON."""
    if callable(path):
        return path(data)
    for key in path.split('.'):
        data = data[int(key)] if isinstance(data, list) else data[key]
    return data


def same(printed: str, value: Any) -> bool:
    """Whether a printed figure is ``value`` at its printed precision (text: equal as text)."""
    text = printed.replace(',', '')
    if not re.fullmatch(r'-?\d+(\.\d+)?', text):
        return printed == str(value)
    decimals = len(text.split('.')[1]) if '.' in text else 0
    return round(float(value), decimals) == float(text)


@pytest.mark.parametrize('page, pattern, published, values', FIGURES,
                         ids=[f'{row[0]}:{i}' for i, row in enumerate(FIGURES)])
def test_a_quoted_figure_is_its_published_files(page, pattern, published, values):
    text = open(os.path.join(ROOT, page)).read()
    matches = list(re.finditer(pattern, text))
    assert len(matches) == 1, f'{page}: {len(matches)} matches of {pattern!r} (the text changed: update FIGURES)'
    groups = matches[0].groups()
    assert len(groups) == len(values), f'{pattern!r}: {len(groups)} groups, {len(values)} values'
    data = load(published)
    wrong = [(printed, lookup(data, path)) for printed, path in zip(groups, values)
             if not same(printed, lookup(data, path))]
    assert not wrong, f'{page} quotes {wrong} as (printed, {published}) pairs'


def test_the_checker_rejects_a_wrong_figure():
    assert same('0.016', 0.015873) and same('112,080', 112080) and same('cold_start', 'cold_start')
    assert not same('0.017', 0.015873) and not same('8.5', 8.419) and not same('every_step', 'cold_start')


def test_the_readme_stays_short():
    assert len(open(os.path.join(ROOT, 'README.md')).read().splitlines()) <= 400


def test_the_published_index_names_every_folder_and_its_headline_files():
    index = open(os.path.join(ROOT, PUB, 'README.md')).read()
    rows = dict(re.findall(r'^\| \[(\w+)/\]\(\w+/README\.md\) \| .* \| (.+) \|$', index, re.M))
    folders = sorted(d for d in os.listdir(os.path.join(ROOT, PUB)) if os.path.isdir(os.path.join(ROOT, PUB, d)))
    assert sorted(rows) == folders
    for folder, cell in rows.items():
        names = re.findall(r'`([^`]+)`', cell)
        assert names, folder
        for name in names:      # `comparison-none.md` / `.json`: a bare extension is the previous file's
            assert os.path.exists(os.path.join(ROOT, PUB, folder, name)) or name.startswith('.'), (folder, name)
