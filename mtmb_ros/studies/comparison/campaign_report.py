"""The report of a comparison campaign (:mod:`campaign`), one per stop-rule set.

Per rule set, from the finished experiments (``summary.json`` state ``done``): both metrics per algorithm with
mean +- std, median and quartiles, the exact two-sided Mann-Whitney p of MTMB-MAP-Elites against each baseline
and Cliff's delta (:mod:`comparison`); a per-task table recounted from the logs: random search's solution
density (the share of its evaluations of the task that are solutions), the solution cells each algorithm found
(mean over its replications) and MTMB / random; the progress plot and MTMB / random against the density.
Files: ``comparison-<rule>.json`` (reproduce125's ``comparison.json`` schema plus ``rule_set``, ``effect_sizes``
and ``per_task``), ``comparison-<rule>.md``, ``comparison-<rule>.png``, ``density-<rule>.png``.
"""

import gzip
import os
import shutil
from typing import Dict, List, Mapping, Optional, Sequence, Set, Tuple

import numpy as np

from mtmb_ros.experiment import results as res
from mtmb_ros.experiment.summary import Summary
from . import campaign, campaign_decision, campaign_stability
from . import stats as comparison
from .documents import CampaignComparison, CampaignJson, HandSet, PerTask, PerTaskCounts, RuleComparison

comparison.NAMES.setdefault('grid_paper', "Grid search (the paper's grids)")


def finished(out: str, camp: CampaignJson) -> Dict[str, Dict[str, List[str]]]:
    """``{rule set: {label: [finished folders, by replication]}}`` (labels with none left out)."""
    cfg = campaign.settings(camp)
    compare = cfg.compare
    done: Dict[str, Dict[str, List[str]]] = {}
    for rule in campaign.rule_sets_of(cfg):
        by = {}
        for label in compare.algorithms:
            fs = [campaign.folder(out, rule, label, k) for k in range(campaign.runs_of(compare, label))]
            fs = [f for f in fs if campaign.is_done(f)]
            if fs:
                by[label] = fs
        done[rule] = by
    return done


def cliffs_delta(a: Sequence[Optional[float]], b: Sequence[Optional[float]]) -> Optional[float]:
    """P(x > y) - P(x < y) over the pairs of defined values (None without any)."""
    x = np.array([v for v in a if v is not None], dtype=float)
    y = np.array([v for v in b if v is not None], dtype=float)
    if not x.size or not y.size:
        return None
    return float(np.sign(x[:, None] - y[None, :]).mean())


def solution_cells(folder: str, tasks: int, f_max: float) -> Dict[int, Set[Tuple[int, ...]]]:
    """Per task, the distinct solution cells the log of ``folder`` reached (:func:`comparison.recount`'s)."""
    cells: Dict[int, Set[Tuple[int, ...]]] = {t: set() for t in range(tasks)}
    for r in res.read_log(os.path.join(folder, res.LOG)):
        c = r['cells']
        if c is not None and r['fitness'] >= f_max - 1e-9:
            cells[int(r['task'])].add(tuple(c))
    return cells


def density(folders: Sequence[str], tasks: int, f_max: float) -> List[Optional[float]]:
    """Per task, the share of the evaluations of ``folders`` (random search) that are solutions."""
    n, hit = np.zeros(tasks), np.zeros(tasks)
    for f in folders:
        for r in res.read_log(os.path.join(f, res.LOG)):
            t = int(r['task'])
            n[t] += 1
            hit[t] += r.get('cells') is not None and r['fitness'] >= f_max - 1e-9
    return [float(h / k) if k else None for h, k in zip(hit, n)]


def cell_counts(folders: Mapping[str, Sequence[str]], tasks: int, f_max: float) -> Dict[str, np.ndarray]:
    """Per algorithm, its runs x tasks counts of distinct solution cells, recounted from the logs."""
    return {a: np.array([[len(c) for _, c in sorted(solution_cells(f, tasks, f_max).items())] for f in fs])
            for a, fs in folders.items()}


def per_task(folders: Mapping[str, Sequence[str]], tasks: int, f_max: float) -> PerTask:
    """Return the per-task table: random search's density, solution cells per algorithm, MTMB / random.

    ``cells`` is the mean over an algorithm's runs, ``solved_by`` how many of its ``runs`` solved the task:
    where the difference in tasks solved comes from.
    """
    counts = cell_counts(folders, tasks, f_max)
    found = {a: c.mean(axis=0) for a, c in counts.items()}
    out: PerTaskCounts = {'cells': {a: [float(v) for v in x] for a, x in found.items()},
                          'solved_by': {a: [int(v) for v in (c > 0).sum(axis=0)] for a, c in counts.items()},
                          'runs': {a: len(fs) for a, fs in folders.items()}}
    if 'random' in folders:
        out['random_density'] = density(folders['random'], tasks, f_max)
    if 'random' in found and 'mtmb' in found:
        out['mtmb_over_random'] = [float(m / r) if r else None for m, r in zip(found['mtmb'], found['random'])]
    return {**out, 'by_hands': by_hands(counts)}


HAND_SETS = ('right', 'both')        # task t uses the right hand for even t, both hands for odd t (make_tasks)


def by_hands(counts: Mapping[str, np.ndarray], reference: str = 'mtmb') -> Dict[str, HandSet]:
    """Both metrics on each hand set's tasks alone: per algorithm, described over runs, and MTMB's p.

    ``counts[a]`` is runs x tasks (solution cells). Per run: the % of the hand set's tasks solved, and its
    solutions per solved task (None when it solved none); ``tests``: two-sided Mann-Whitney of ``reference``
    against each other algorithm.
    """
    out: Dict[str, HandSet] = {}
    for k, hands in enumerate(HAND_SETS):
        values: Dict[str, comparison.ReplicationValues] = {}
        for a, c in counts.items():
            sub = c[:, k::len(HAND_SETS)]
            solved = sub > 0
            values[a] = {'tasks_solved_pct': [100.0 * float(s.mean()) for s in solved],
                         'solutions_per_solved_task': [float(r[s].sum() / s.sum()) if s.any() else None
                                                       for r, s in zip(sub, solved)]}
        out[hands] = {'tasks': int(counts[next(iter(counts))][:, k::len(HAND_SETS)].shape[1]),
                      'statistics': {a: {m: comparison.describe(v[m]) for m in comparison.METRICS}
                                     for a, v in values.items()},
                      'tests': {m: {a: comparison.mann_whitney(values[reference][m], v[m]) for a, v in values.items()
                                    if a != reference} for m in comparison.METRICS} if reference in values else {}}
    return out


def hands_table(bh: Mapping[str, HandSet], reference: str = 'mtmb') -> List[str]:
    """Return the Markdown table of :func:`by_hands`: per hand set and algorithm, both metrics and MTMB's p."""
    lines = ['| hands | algorithm | % of its tasks solved | p | solutions per solved task | p |',
             '| --- | --- | --- | --- | --- | --- |']
    for hands, part in bh.items():
        for a, st in part['statistics'].items():
            tests = [part['tests'].get(m, {}).get(a) for m in comparison.METRICS]
            p = ['' if a == reference else comparison.p_text(t) for t in tests]
            lines.append(f'| {hands} ({part["tasks"]} tasks) | {comparison.NAMES.get(a, a)} | '
                         f'{comparison.cell_text(st["tasks_solved_pct"], 1)} | {p[0]} | '
                         f'{comparison.cell_text(st["solutions_per_solved_task"], 2)} | {p[1]} |')
    return lines


def rule_report(out: str, rule: str, folders: Mapping[str, Sequence[str]], camp: CampaignJson
                ) -> CampaignComparison:
    """Write the report files of one rule set; return its comparison dict."""
    from mtmb_ros.experiment import plots
    f_max = float(campaign.settings(camp).scenario.max_time)
    base_cmp = comparison.compare(dict(folders))
    ref = base_cmp['reference']
    algs = base_cmp['algorithms']
    effect_sizes: Dict[str, Dict[str, Optional[float]]] = {
        m: {a: cliffs_delta(algs[ref][m], row[m]) for a, row in algs.items() if a != ref}
        for m in comparison.METRICS} if ref in algs else {}
    pt = per_task(folders, base_cmp['tasks'], f_max)
    decision = campaign_decision.decide(base_cmp, cell_counts(folders, base_cmp['tasks'], f_max))
    if decision is not None:        # a verdict on fewer runs than planned is provisional: say how many it read
        compare = campaign.settings(camp).compare
        decision['runs'] = {a: [len(folders.get(a, ())), campaign.runs_of(compare, a)] for a in ('mtmb', 'random')}
    head: RuleComparison = {**base_cmp, 'rule_set': rule, 'effect_sizes': effect_sizes, 'per_task': pt,
                            'decision': decision}
    if 'mtmb' in folders and 'random_density' in pt:
        head['transfer'] = campaign_decision.transfer(folders['mtmb'], pt['random_density'], f_max)
    sums: Dict[str, List[Summary]] = {a: [res.read_json(os.path.join(f, 'summary.json')) for f in fs]
                                      for a, fs in folders.items()}
    cmp: CampaignComparison = {
        **head, 'evaluations': sum(s['evaluations'] for ss in sums.values() for s in ss),
        'episodes_simulated': sum(s['evaluations'] - s.get('reused_episodes', 0) for ss in sums.values() for s in ss),
        'paper': comparison.PAPER, 'stability': campaign_stability.load(out, rule)}
    base = os.path.join(out, f'comparison-{rule}')
    res.write_json(base + '.json', cmp, indent=1)
    with open(base + '.md', 'w') as f:
        f.write('\n'.join(markdown(cmp)) + '\n')
    curves = {comparison.NAMES.get(a, a): [s['curve'] for s in ss] for a, ss in sums.items()}
    plots.plot_progress(curves, base + '.png', f'stop rules {rule}: {cmp["tasks"]} tasks, '
                        f'{cmp["evaluations_per_task"]} evaluations per task')
    if 'mtmb_over_random' in cmp['per_task']:
        plot_density(cmp['per_task'], os.path.join(out, f'density-{rule}.png'), rule)
    return cmp


def markdown(cmp: CampaignComparison) -> List[str]:
    """Return the report of one rule set: the table, effect sizes, the conclusion and the per-task table."""
    ref = cmp['reference']
    reps = {a: len(r['folders']) for a, r in cmp['algorithms'].items()}
    lines = [f'# Comparison, stop rules `{cmp["rule_set"]}`: {cmp["tasks"]} tasks, {cmp["evaluations_per_task"]} '
             f'evaluations per task', '', *comparison.table(cmp), '',
             'Replications: ' + ', '.join(f'{comparison.NAMES.get(a, a)} {n}' for a, n in reps.items())
             + f'. Episodes: {cmp["evaluations"]} evaluations, {cmp["episodes_simulated"]} simulated.', '']
    if cmp['effect_sizes']:
        lines += [f"Cliff's delta of {comparison.NAMES.get(ref, ref)} against each baseline (1: every run of it "
                  'above every run of the baseline):', '']
        for m, by in cmp['effect_sizes'].items():
            lines.append(f'- {comparison.METRIC_NAMES[m]}: ' + ', '.join(
                f'{comparison.NAMES.get(a, a)} {"-" if d is None else f"{d:+.2f}"}' for a, d in by.items()))
        lines.append('')
    lines += [comparison.conclusion(cmp), '']
    lines += decision_lines(cmp)
    lines += campaign_stability.describe(cmp.get('stability'))
    pt = cmp['per_task']
    if 'by_hands' in pt:
        lines += ['The same metrics on each hand set\'s tasks alone (per run; p: two-sided Mann-Whitney of '
                  f'{comparison.NAMES.get(ref, ref)} against each baseline):', '',
                  *hands_table(pt['by_hands'], ref), '']
    labels = list(pt['cells'])
    head = ['task', 'hands'] + (['random density'] if 'random_density' in pt else []) \
        + [f'cells {a}' for a in labels] + (['mtmb / random'] if 'mtmb_over_random' in pt else [])
    lines += ['Per task: solution cells found (mean over replications; in brackets, the runs that solved the task '
              'of the runs).', '', '| ' + ' | '.join(head) + ' |',
              '|' + ' --- |' * len(head)]
    for t in range(cmp['tasks']):
        row = [str(t), 'right' if t % 2 == 0 else 'both']
        if 'random_density' in pt:
            d = pt['random_density'][t]
            row.append('-' if d is None else f'{100 * d:.1f}%')
        row += [f'{pt["cells"][a][t]:.1f} ({pt["solved_by"][a][t]}/{pt["runs"][a]})' for a in labels]
        if 'mtmb_over_random' in pt:
            q = pt['mtmb_over_random'][t]
            row.append('-' if q is None else f'{q:.2f}')
        lines.append('| ' + ' | '.join(row) + ' |')
    return lines


def decision_lines(cmp: CampaignComparison) -> List[str]:
    """Return the Markdown lines of the decision rule (doc/reproduction.md) and the transfer between tasks."""
    d, lines = cmp.get('decision'), []
    if d:
        cells = d['solution_cells']['values']
        runs = d.get('runs') or {}
        short = {a: r for a, r in runs.items() if r[0] < r[1]}
        on = ('; provisional, on ' + ' and '.join(f'{r[0]} of the {r[1]} {comparison.NAMES.get(a, a)} runs'
                                                  for a, r in short.items())) if short else ''
        lines += [f"Decision rule (doc/reproduction.md{on}): **{d['verdict']}**: " + '; '.join(d['reasons']) + '.',
                  '', 'Solution cells summed over the tasks, per run: ' + '; '.join(
                      f"{comparison.NAMES.get(a, a)} {', '.join(str(int(v)) for v in vs)}" for a, vs in cells.items())
                  + '.', '']
    tr = cmp.get('transfer')
    if tr and tr['children']:
        kinds = [(k, tr[k]) for k in campaign_decision.KINDS]
        lines += [f"Transfer (MTMB-MAP-Elites' {tr['children']} children, parents from the log): " + '; '.join(
            f"{k.replace('_', ' ')} situation(s) {_pct(v['share'])}, solutions {_pct(v['solution_rate'])} "
            f"against random search's {_pct(v['random_density'])} on the same tasks"
            for k, v in kinds if v['children']) + '.', '']
    return lines


def _pct(x: Optional[float]) -> str:
    return '-' if x is None else f'{100 * x:.1f}%'


def plot_density(pt: PerTask, path: str, rule: str) -> None:
    """MTMB / random solution cells per task against random search's solution density."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(6, 4))
    for hands, parity, marker in (('right hand', 0, 'o'), ('both hands', 1, 's')):
        pts = [(d, q) for t, (d, q) in enumerate(zip(pt['random_density'], pt['mtmb_over_random']))
               if t % 2 == parity and d is not None and q is not None]
        if pts:
            ax.scatter([100 * d for d, _ in pts], [q for _, q in pts], marker=marker, label=hands)
    ax.axhline(1.0, color='grey', lw=0.8)
    ax.set_xlabel("random search's solution density (% of its evaluations)")
    ax.set_ylabel('MTMB / random solution cells')
    ax.set_title(f'per task, stop rules {rule} (tasks random search solved)')
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def report(out: str, camp: CampaignJson, publish: Optional[str] = None) -> Dict[str, CampaignComparison]:
    """Report every rule set with finished experiments; copy the outputs into ``publish``; return the dicts."""
    done = finished(out, camp)
    cmps = {rule: rule_report(out, rule, by, camp) for rule, by in done.items() if by}
    for cmp in cmps.values():
        print('\n'.join(markdown(cmp)[:4 + len(cmp['algorithms'])]), flush=True)
    if publish:
        publish_to(out, camp, os.path.abspath(publish))
    return cmps


def started(out: str, camp: CampaignJson) -> List[str]:
    """Return the experiment folders of the campaign that have a log (finished or not)."""
    return [f for j in campaign.plan(campaign.settings(camp)) for f in j.folders(out)
            if os.path.exists(os.path.join(f, res.LOG))]


def publish_to(out: str, camp: CampaignJson, target: str) -> None:
    """Copy the reports, stability re-runs, campaign.json, provenance.json, each started experiment's logs.

    Per started experiment: its summary and its gzipped log.

    An unfinished experiment is published too (its ``summary.json`` says its state): the published folder is
    enough to resume the campaign elsewhere (:func:`restore`).
    """
    os.makedirs(target, exist_ok=True)
    for name in sorted(os.listdir(out)):
        kept = name.startswith(('comparison-', 'density-', 'stability-'))
        if kept or name in (campaign.CAMPAIGN, campaign.PROVENANCE):
            shutil.copyfile(os.path.join(out, name), os.path.join(target, name))
    for f in started(out, camp):
        dst = os.path.join(target, os.path.relpath(f, out))
        os.makedirs(dst, exist_ok=True)
        if os.path.exists(os.path.join(f, 'summary.json')):
            shutil.copyfile(os.path.join(f, 'summary.json'), os.path.join(dst, 'summary.json'))
        with open(os.path.join(f, res.LOG), 'rb') as src, gzip.GzipFile(
                os.path.join(dst, res.LOG + '.gz'), 'wb', compresslevel=9, mtime=0) as gz:
            shutil.copyfileobj(src, gz)


def restore(source: str, out: str) -> List[str]:
    """Recreate a campaign in ``out`` from a published folder: campaign.json, provenance, logs, stability re-runs.

    The stability re-runs come back too, so that a resumed check runs only the missing ones.

    Only what ``out`` does not hold is written (a local log is never replaced); each experiment then replays
    its log when the campaign runs. Returns the experiment folders restored.
    """
    os.makedirs(out, exist_ok=True)
    stability = [n for n in sorted(os.listdir(source)) if n.startswith('stability-') and n.endswith('.json')]
    for name in (campaign.CAMPAIGN, campaign.PROVENANCE, *stability):
        if os.path.exists(os.path.join(source, name)) and not os.path.exists(os.path.join(out, name)):
            shutil.copyfile(os.path.join(source, name), os.path.join(out, name))
    restored = []
    for d, _, files in sorted(os.walk(source)):
        if res.LOG + '.gz' not in files:
            continue
        dst = os.path.join(out, os.path.relpath(d, source))
        if os.path.exists(os.path.join(dst, res.LOG)):
            continue
        os.makedirs(dst, exist_ok=True)
        with gzip.open(os.path.join(d, res.LOG + '.gz'), 'rb') as src, open(os.path.join(dst, res.LOG), 'wb') as f:
            shutil.copyfileobj(src, f)
        restored.append(dst)
    return restored
