"""Fidelity figure: how many tasks can be solved at all, under each stop-rule set.

For each situation, a G x G grid of right-hand targets over the command range (D-Reflex: 21 x 21 over X in
[-0.75, 0.75] m, Z in [0.25, 1.75] m, 7 cm in front of the wall) and, on the first ``--both-situations``, a
B^4 grid of both-hands targets. Every episode runs once past all self-collision events and gives its outcome
under every rule set (``Evaluator.evaluate(..., all_rules=True)``, ``mtmb_ros/scenario/stop_rules.py``).

A contact *saves* a task when the episode reaches f_max with every hand of the task on the wall (a solution in
the paper's sense: it has a behaviour). Situations are sampled under the rule set ``none``; a situation whose
pre-fault run would be rejected under a rule set (it would have been redrawn) is left out of that rule set's
figures and counted in ``prefault_rejected``.

Usage: python bench/fidelity.py [--situations 20] [--grid 21] [--both-situations 10] [--both-grid 4]
[--seed 0] [--jobs 2] [--config FILE] [--set YAML] [--name LABEL] [--out DIR]
(--set overrides config sections, e.g. '{controller: {hand_contact: reflex}}'; --jobs runs situations in that
many processes; --out keeps each finished situation's counts in DIR, so that a stopped run resumes where it
stopped with the same arguments.) Prints a table per rule set and one JSON line per rule set.
"""

import argparse
import collections
import hashlib
import json
import multiprocessing
import os
import re
import time

import yaml

from mtmb_ros.config import load_config
from mtmb_ros.experiment.situations import sample_situation
from mtmb_ros.procs import die_with_parent
from mtmb_ros.reflex import candidates
from mtmb_ros.scenario.episode import Evaluator
from mtmb_ros.scenario.stop_rules import RULE_SETS


def _stop_key(text):
    """Return a short name for what stopped an episode: a body or sphere pair, 'height gap', 'timeout', ..."""
    if 'height gap' in text:
        return 'height gap'
    m = re.search(r': (.*)$', text)
    if not m:
        return text.split(' at ')[0]
    first = m.group(1).split(', ')[0]
    return re.sub(r'#\d+', '', first)


def _config(args):
    overrides = yaml.safe_load(args.set) if args.set else {}
    overrides = dict(overrides or {})
    overrides['scenario'] = dict(overrides.get('scenario') or {}, stop_rules='none')
    return overrides


def _run_situation(job):
    """Evaluate the grids on one situation (in a worker process); return per-rule counts."""
    i, args = job
    cfg = load_config(args.config, _config(args))
    ev = Evaluator(cfg, all_rules=True)
    sc = cfg.scenario
    t0 = time.perf_counter()
    s = sample_situation(i, args.seed, ev)
    t_sample = time.perf_counter() - t0
    cmds = [('right', tuple(c)) for c in candidates.grid('right', sc, args.grid)]
    if i < args.both_situations:
        cmds += [('both', tuple(c)) for c in candidates.grid('both', sc, args.both_grid)]
    per_rule = {r: {'right': [0, 0], 'both': [0, 0], 'status': collections.Counter(),
                    'stops': collections.Counter()} for r in RULE_SETS}
    t1 = time.perf_counter()
    for hands, cmd in cmds:
        res = ev.evaluate(s, hands, cmd, all_rules=True)
        for rule, o in res.outcomes.items():
            d = per_rule[rule]
            saved = candidates.saves(o.fitness, o.cells, sc.max_time)
            d[hands][0] += 1
            d[hands][1] += saved
            d['status'][o.status] += 1
            if o.status != 'timeout':
                d['stops'][f"{o.status}: {_stop_key(o.event)}"] += 1
    info = {'id': s.id, 'faults': str(s.faults), 'wall': [s.wall.distance, s.wall.angle], 'draws': s.draws,
            'prefault': dict(s.prefault or {})}
    return info, per_rule, t_sample, time.perf_counter() - t1, len(cmds)


def _run_key(args):
    """Return a short key of everything that decides a situation's counts (the arguments but jobs and name)."""
    fields = {k: v for k, v in vars(args).items() if k not in ('jobs', 'name', 'out')}
    if args.config:
        with open(args.config) as f:
            fields['config_text'] = f.read()
    return hashlib.sha256(json.dumps(fields, sort_keys=True).encode()).hexdigest()[:10]


def _stored(path):
    """Return a situation's stored result, counters restored, or None when it has not finished."""
    if not os.path.exists(path):
        return None
    with open(path) as f:
        info, per_rule, ts, te, n = json.load(f)
    for d in per_rule.values():
        d['status'] = collections.Counter(d['status'])
        d['stops'] = collections.Counter(d['stops'])
    return info, per_rule, ts, te, n


def _store(path, result):
    """Write a situation's result atomically (a stop mid-write leaves no half file)."""
    with open(path + '.tmp', 'w') as f:
        json.dump(result, f)
    os.replace(path + '.tmp', path)


def summarise(rule, results, args, minutes, default_rule):
    """Return the figures of one rule set over all situations (those its pre-fault check would reject left out)."""
    kept = [(info, pr[rule]) for info, pr, *_ in results if rule not in info['prefault']]
    both = [(info, d) for info, d in kept if info['id'] < args.both_situations]
    status, stops = collections.Counter(), collections.Counter()
    for _, d in kept:
        status.update(d['status'])
        stops.update(d['stops'])
    n_right = sum(d['right'][0] for _, d in kept)
    right_saved = sum(d['right'][1] for _, d in kept)
    n_both = sum(d['both'][0] for _, d in both)
    both_saved = sum(d['both'][1] for _, d in both)
    solvable = sum((d['right'][1] > 0) + (d['both'][1] > 0) for _, d in both)

    def pct(a, b):
        return round(100.0 * a / b, 1) if b else None
    return {
        'bench': 'fidelity', 'rules': rule, 'default': rule == default_rule, 'name': args.name,
        'set': args.set, 'situations': args.situations, 'right_grid': args.grid,
        'both_situations': args.both_situations, 'both_grid': args.both_grid,
        'prefault_rejected': len(results) - len(kept),
        'right_situations_saved_pct': pct(sum(d['right'][1] > 0 for _, d in kept), len(kept)),
        'right_contacts_saved_pct': pct(right_saved, n_right),
        'both_situations_saved_pct': pct(sum(d['both'][1] > 0 for _, d in both), len(both)),
        'both_contacts_saved_pct': pct(both_saved, n_both),
        'tasks_solvable_pct': pct(solvable, 2 * len(both)),
        'statuses': dict(status), 'top_stops': stops.most_common(6),
        'episodes': sum(n for *_, n in results), 'minutes': round(minutes, 1)}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--situations', type=int, default=20)
    ap.add_argument('--grid', type=int, default=21)
    ap.add_argument('--both-situations', type=int, default=10)
    ap.add_argument('--both-grid', type=int, default=4)
    ap.add_argument('--seed', type=int, default=0)
    ap.add_argument('--jobs', type=int, default=2)
    ap.add_argument('--config', default=None)
    ap.add_argument('--set', default=None, help='YAML mapping of config sections overriding the config')
    ap.add_argument('--name', default='', help='a label for this set-up in the JSON lines')
    ap.add_argument('--out', default=None, help='folder keeping finished situations (a rerun resumes)')
    args = ap.parse_args(argv)
    load_config(args.config, _config(args))      # a bad --set fails here, before any worker starts
    default_rule = (yaml.safe_load(args.set or '{}') or {}).get('scenario', {}).get('stop_rules')
    default_rule = default_rule or load_config(args.config).scenario.stop_rules
    rule_sets = list(RULE_SETS)     # robot_meshes too: without self-contacts they are detected, with no force
    paths = {}
    if args.out:
        os.makedirs(args.out, exist_ok=True)
        key = _run_key(args)
        paths = {i: os.path.join(args.out, f'situation-{i:03d}-{key}.json') for i in range(args.situations)}
    done = {i: r for i, r in ((i, _stored(p)) for i, p in paths.items()) if r is not None}
    jobs = [(i, args) for i in range(args.situations) if i not in done]
    if done:
        print(f'{len(done)} situations taken from {args.out}', flush=True)
    results = [done[i] for i in sorted(done)]
    t0 = time.perf_counter()
    with multiprocessing.get_context('spawn').Pool(max(1, args.jobs), initializer=die_with_parent) as pool:
        for info, per_rule, ts, te, n in pool.imap(_run_situation, jobs):
            results.append((info, per_rule, ts, te, n))
            if args.out:
                _store(paths[info['id']], (info, per_rule, ts, te, n))
            saved = {r: (per_rule[r]['right'][1], per_rule[r]['both'][1]) for r in RULE_SETS}
            print(f"situation {info['id']:3d} ({info['faults']}; wall {info['wall'][0]:.2f} m "
                  f"{info['wall'][1]:+.2f} rad; draws {info['draws']}): saving right/both contacts "
                  + ', '.join(f'{r} {a}/{b}' + (' (pre-fault)' if r in info['prefault'] else '')
                              for r, (a, b) in saved.items())
                  + f'; {te / max(n, 1):.2f} s/episode', flush=True)
    results.sort(key=lambda r: r[0]['id'])
    minutes = (time.perf_counter() - t0) / 60
    rows = [summarise(r, results, args, minutes, default_rule) for r in rule_sets]
    for r in rows:
        r['resumed_situations'] = len(done)     # taken from --out; minutes counts this run only
    print(f"\n{'rules':14s} {'pre-fault':>9s} {'right sit %':>11s} {'right cont %':>12s} {'both sit %':>10s} "
          f"{'both cont %':>11s} {'solvable %':>10s}  top stops")
    for r in rows:
        def f(v):
            return '-' if v is None else f'{v:.1f}'
        print(f"{r['rules'] + (' *' if r['default'] else ''):14s} {r['prefault_rejected']:9d} "
              f"{f(r['right_situations_saved_pct']):>11s} {f(r['right_contacts_saved_pct']):>12s} "
              f"{f(r['both_situations_saved_pct']):>10s} {f(r['both_contacts_saved_pct']):>11s} "
              f"{f(r['tasks_solvable_pct']):>10s}  {r['top_stops'][:3]}")
    print(f"({rows[0]['episodes']} episodes in {minutes:.1f} min; * = the configuration's rule set)")
    for r in rows:
        print(json.dumps(r))


if __name__ == '__main__':
    main()
