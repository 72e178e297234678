"""The stability check of a comparison campaign: its solutions re-run with a longer timeout, per rule set.

The paper re-runs its solutions for 15 s: a solution that falls between f_max (10 s) and then was saved by the
timeout only. Per rule set and algorithm label, a seeded sample of ``compare.stability_sample`` distinct
solutions (elites of fitness f_max in the finished experiments' archives; all of them with 0) is re-run under
that rule set with a ``compare.stability_time`` timeout. One episode per distinct (situation, hands, command)
and rule set, whatever the labels that found it; ``stability-<rule>.json`` keeps every episode, so a resumed
check runs only the new ones. Each record says what ended the episode: status, time and the stop's event (the
body in contact, the height gap, the colliding spheres).
"""

import os
from typing import Any, Dict, Iterable, List, Mapping, Optional, Sequence, Tuple

from mtmb_ros.config import Config
from mtmb_ros.experiment import results as res
from mtmb_ros.experiment.situations import FolderSituation
from mtmb_ros.experiment.summary import TaskArchive
from . import campaign
from .documents import CampaignJson, LabelStability, StabilityEpisode, StabilityFile, StabilityReport, StabilitySummary
from .reproduction import choose_solutions

Key = Tuple[int, str, Tuple[float, ...]]


def solutions(folders: Sequence[str], f_max: float) -> List[Key]:
    """Return the distinct solutions, as (situation, hands, command), in the archives of ``folders``."""
    keys = set()
    for f in folders:
        archives: List[TaskArchive] = res.read_json(os.path.join(f, 'archives.json'))
        for t in archives:
            for e in t['elites']:
                if e['fitness'] >= f_max - 1e-9:
                    command = tuple(round(float(c), 12) for c in e['command'])
                    keys.add((int(t['situation']), str(t['hands']), command))
    return sorted(keys)


def plan(done: Mapping[str, Mapping[str, Sequence[str]]], cfg: Config) -> Dict[str, Dict[str, List[Key]]]:
    """Return ``{rule: {label: [the solutions to re-run]}}``: a seeded sample per rule set and label."""
    sample = int(cfg.compare.stability_sample)
    f_max = float(cfg.scenario.max_time)
    return {rule: {label: choose_solutions(solutions(fs, f_max), sample) for label, fs in by.items()}
            for rule, by in done.items()}


def _path(out: str, rule: str) -> str:
    return os.path.join(out, f'stability-{rule}.json')


def _read(out: str, rule: str) -> Dict[Key, StabilityEpisode]:
    if not os.path.exists(_path(out, rule)):
        return {}
    stability: StabilityFile = res.read_json(_path(out, rule))
    return {(d['situation'], d['hands'], tuple(d['command'])): d for d in stability['episodes']}


def rerun(args: Tuple[Config, Sequence[FolderSituation], str, Key, float]) -> StabilityEpisode:
    """Re-run one solution under ``rule`` with a ``t_long`` timeout (a pool job); return its record."""
    from mtmb_ros.scenario.situation import situation_from_dict
    cfg, meta, rule, key, t_long = args
    ev = campaign._evaluator(cfg, rule)
    s = situation_from_dict(campaign.talos_meta(meta[key[0]]), ev.cfg.scenario)
    r = ev.evaluate(ev.prepared(s), key[1], key[2], max_time=t_long)
    ended = [e for e in r.events if not e.startswith(('right hand on', 'left hand on', 'QP solved with'))]
    return {'situation': key[0], 'hands': key[1], 'command': list(key[2]), 'fitness': r.fitness,
            'status': r.status, 'event': ended[-1] if ended else r.status, 'wall_time': r.wall_time}


def check(out: str, camp: CampaignJson, done: Mapping[str, Mapping[str, Sequence[str]]],
          imap: Any = map) -> Dict[str, StabilitySummary]:
    """Run what the check still lacks (``imap`` may be a pool's); write and return ``{rule: stability}``."""
    cfg = campaign.settings(camp)
    t_long = float(cfg.compare.stability_time)
    f_max = float(cfg.scenario.max_time)
    todo = plan(done, cfg)
    out_all = {}
    for rule, by in todo.items():
        known = _read(out, rule)
        keys = sorted({k for ks in by.values() for k in ks} - set(known))
        d: StabilityEpisode
        for d in imap(rerun, [(cfg, camp['situations'], rule, k, t_long) for k in keys]):
            known[(d['situation'], d['hands'], tuple(d['command']))] = d
            running: StabilityFile = {'stability_time': t_long, 'episodes': list(known.values())}
            res.write_json(_path(out, rule), running, indent=1)
        out_all[rule] = summary(by, known, f_max, t_long, done[rule])
        written: StabilityFile = {'stability_time': t_long, 'by_label': out_all[rule]['by_label'],
                                  'episodes': list(known.values())}
        res.write_json(_path(out, rule), written, indent=1)
    return out_all


def summary(by: Mapping[str, Iterable[Key]], known: Mapping[Key, StabilityEpisode], f_max: float, t_long: float,
            folders: Mapping[str, Sequence[str]]) -> StabilitySummary:
    """Per label: distinct solutions, re-run, fell before ``t_long``, and the statuses of those falls."""
    labels: Dict[str, LabelStability] = {}
    for label, keys in by.items():
        runs = [known[k] for k in keys if k in known]
        fell = [d for d in runs if d['fitness'] < t_long - 1e-9]
        statuses: Dict[str, int] = {}
        for d in fell:
            statuses[d['status']] = statuses.get(d['status'], 0) + 1
        labels[label] = {'distinct_solutions': len(solutions(folders[label], f_max)), 'rerun': len(runs),
                         'fell': len(fell), 'share_fell': len(fell) / len(runs) if runs else None,
                         'statuses_of_falls': statuses}
    return {'by_label': labels}


def describe(stability: Optional[StabilityReport]) -> List[str]:
    """Return the Markdown lines of one rule set's stability check."""
    if not stability:
        return []
    lines = [f'Stability: the solutions re-run with a {stability["stability_time"]:g} s timeout (a seeded sample '
             'per algorithm).', '', '| algorithm | distinct solutions | re-run | fell | share | how they fell |',
             '| --- | --- | --- | --- | --- | --- |']
    for label, d in stability['by_label'].items():
        share = '-' if d['share_fell'] is None else f'{100 * d["share_fell"]:.1f}%'
        how = ', '.join(f'{k} {v}' for k, v in sorted(d['statuses_of_falls'].items())) or '-'
        lines.append(f'| {label} | {d["distinct_solutions"]} | {d["rerun"]} | {d["fell"]} | {share} | {how} |')
    return lines + ['']


def load(out: str, rule: str) -> Optional[StabilityReport]:
    """Return the written stability check of ``rule`` (without its episodes), or None."""
    if not os.path.exists(_path(out, rule)):
        return None
    d: StabilityFile = res.read_json(_path(out, rule))
    return None if 'by_label' not in d else {'stability_time': d['stability_time'], 'by_label': d['by_label']}
