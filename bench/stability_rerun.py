r"""Re-run a seeded sample of a campaign's checked solutions under friction variants, side by side in one run.

A comparison campaign (bench/comparison.py) keeps its configuration and situations in ``campaign.json`` and its
stability check in ``stability-<rule set>.json`` (every solution re-run with a 15 s timeout). This bench takes,
per rule set, a seeded sample of the solutions that fell between f_max and the timeout (*unstable*) and of those
that stood (*stable*), and re-runs each with that timeout under the campaign's own configuration and situations
(settings added after the campaign at their NEUTRAL value, so ``base`` reproduces the file) and under every
``--variant`` (JSON overrides on top of it), variant after variant on each solution, so that machine load hits
them alike. A variant that changes the physics before the fault prepares the situation again (it may reject it).

Per variant it prints: per stratum the solutions still saved at f_max and those standing at the timeout, the
late falls among the saved ones (the paper: 1 of 310), the median slide of the hands on the wall from their
first touch to the end (saved episodes), how many base episodes reproduce the file's fitness, and the CPU per
simulated second against ``base``. One JSON line per variant; ``--out`` keeps them with every episode.

    .venv/bin/python bench/stability_rerun.py --campaign results/published/comparison --per-stratum 20 \
        --variant 'noslip10={simulation: {noslip_iterations: 10}}' --jobs 2 --out rerun.json
"""

import argparse
import json
import multiprocessing
import os
import time

import numpy as np
import yaml

from mtmb_ros.config import config_from_dict, merge
from mtmb_ros.scenario.episode import Evaluator
from mtmb_ros.scenario.situation import situation_from_dict
from mtmb_ros.studies.comparison import campaign

STRATA = ('unstable', 'stable')


def sample(episodes, f_max, t_long, n, seed):
    """Return ``{'unstable': [...], 'stable': [...]}``: up to ``n`` seeded episodes of each stratum, in file order."""
    rng = np.random.default_rng(seed)
    strata = {'unstable': [e for e in episodes if f_max <= e['fitness'] < t_long],
              'stable': [e for e in episodes if e['fitness'] >= t_long]}
    return {k: [v[i] for i in sorted(rng.choice(len(v), min(n, len(v)), replace=False))] for k, v in strata.items()}


def plan(camp_dir, rules, n, seed, f_max):
    """Return the jobs ``(rule, stratum, episode)`` of the sample, rule set by rule set, and the timeout."""
    jobs, t_long = [], None
    for rule in rules:
        data = json.load(open(os.path.join(camp_dir, f'stability-{rule}.json')))
        t_long = float(data['stability_time'])
        for stratum, eps in sample(data['episodes'], f_max, t_long, n, seed).items():
            jobs += [(rule, stratum, e) for e in eps]
    return jobs, t_long


_STATE = {}


def _init(camp_dir, variants):
    from mtmb_ros.procs import die_with_parent
    die_with_parent()
    _STATE['camp'] = campaign.create_or_load(camp_dir, None)      # NEUTRAL settings filled in
    _STATE['variants'] = variants
    _STATE['evaluators'] = {}


def _evaluator(name, rule):
    key = (name, rule)
    if key not in _STATE['evaluators']:
        over = dict(_STATE['variants'])[name]
        raw = merge(merge(_STATE['camp']['config'], {'scenario': {'stop_rules': rule}}), over or {})
        _STATE['evaluators'][key] = Evaluator(config_from_dict(raw))
    return _STATE['evaluators'][key]


def run_one(name, rule, e, t_long):
    """Re-run episode ``e`` (of ``rule``'s stability file) under variant ``name``; return its row."""
    ev = _evaluator(name, rule)
    row = {'situation': e['situation'], 'hands': e['hands'], 'command': list(e['command']),
           'published_fitness': e['fitness']}
    try:
        sit = ev.prepared(situation_from_dict(_STATE['camp']['situations'][e['situation']], ev.cfg.scenario))
    except ValueError as err:           # the variant's physics rejects the situation's pre-fault run
        return dict(row, fitness=None, status='prefault_rejected', event=str(err), slide_m=None, cpu_s=0.0,
                    simulated_s=0.0)
    first, last = {}, {}

    def on_step(side):
        for h in ('right', 'left'):
            if ev.ctl.in_contact(h):
                last[h] = side.sim.hand_position(h)
                first.setdefault(h, last[h])

    c0 = time.process_time()
    r = ev.evaluate(sit, e['hands'], e['command'], max_time=t_long, on_step=on_step)
    cpu = time.process_time() - c0
    ended = [x for x in r.events if not x.startswith(('right hand on', 'left hand on', 'QP solved with'))]
    slide = max((float(np.linalg.norm(last[h] - first[h])) for h in first), default=0.0)
    return dict(row, fitness=float(r.fitness), status=r.status, event=ended[-1] if ended else r.status,
                slide_m=round(slide, 4), cpu_s=round(cpu, 3), simulated_s=round(float(r.fitness) - sit.fault_time, 3))


def run_job(job):
    """Every variant on one sampled solution, in turn; return ``(rule, stratum, {variant: row})``."""
    rule, stratum, e, t_long = job
    return rule, stratum, {name: dict(run_one(name, rule, e, t_long), rule=rule, stratum=stratum)
                           for name, _ in _STATE['variants']}


def _show(row):
    return 'rejected' if row['fitness'] is None else f"{row['fitness']:.2f} {row['status']}"


def _cost(rows):
    return sum(r['cpu_s'] for r in rows) / max(1e-9, sum(r['simulated_s'] for r in rows))


def summary(name, over, rows, base_rows, f_max, t_long):
    """Return the JSON line of one variant (``base_rows``: the base variant's rows, for the cost ratio)."""
    out = {'bench': 'stability_rerun', 'variant': name, 'set': over, 'f_max': f_max, 'timeout': t_long}
    saved_all, late_all = 0, 0
    for stratum in STRATA:
        rs = [r for r in rows if r['stratum'] == stratum]
        saved = [r for r in rs if r['fitness'] is not None and r['fitness'] >= f_max - 1e-9]
        stood = [r for r in saved if r['fitness'] >= t_long - 1e-9]
        saved_all, late_all = saved_all + len(saved), late_all + len(saved) - len(stood)
        out[stratum] = {'episodes': len(rs), 'prefault_rejected': sum(r['status'] == 'prefault_rejected' for r in rs),
                        'saved_at_f_max': len(saved), 'stable_to_timeout': len(stood),
                        'median_slide_m': round(float(np.median([r['slide_m'] for r in saved])), 3) if saved else None,
                        'reproduced': sum(r['fitness'] is not None and abs(r['fitness'] - r['published_fitness'])
                                          < 1e-6 for r in rs)}
    saved = [r for r in rows if r['fitness'] is not None and r['fitness'] >= f_max - 1e-9]
    out['saved_at_f_max'] = saved_all
    out['late_falls'] = late_all
    out['late_fall_share'] = round(late_all / saved_all, 4) if saved_all else None
    out['median_slide_m'] = round(float(np.median([r['slide_m'] for r in saved])), 3) if saved else None
    out['cpu_per_simulated_s'] = round(_cost(rows), 4)
    out['cost_ratio'] = round(_cost(rows) / _cost(base_rows), 3)
    return out


def choose(lines, late_share=0.02, slide_tie=0.01, cost_tie=0.03):
    """Return the variant the rule of doc/fidelity.md ("Hard friction: how the default is chosen") picks, and why."""
    cands = [x for x in lines if x['variant'] != 'base' and x['late_fall_share'] is not None]
    eligible = [x for x in cands if x['late_fall_share'] <= late_share]
    if not eligible:
        best = min(cands, key=lambda x: x['late_fall_share'])
        return best['variant'], [f'no variant has <= {late_share:.0%} late falls: the fewest']
    why = [f"eligible (<= {late_share:.0%} late falls): {', '.join(x['variant'] for x in eligible)}"]
    least = min(x['median_slide_m'] for x in eligible)
    tier = [x for x in eligible if x['median_slide_m'] <= least + slide_tie + 1e-9]
    names = ', '.join(x['variant'] for x in tier)
    why.append(f'median slide within {slide_tie * 100:.0f} cm of {least:.3f} m: {names}')
    cheapest = min(x['cost_ratio'] for x in tier)
    tier = [x for x in tier if x['cost_ratio'] <= cheapest * (1 + cost_tie) + 1e-9]
    why.append(f"CPU within {cost_tie:.0%} of {cheapest:.3f}x: {', '.join(x['variant'] for x in tier)}")

    def sim(x, key, default):
        return (x['set'].get('simulation') or {}).get(key, default)
    tier = [x for x in tier if sim(x, 'friction_from', 'start') == 'start'] or tier
    best = min(tier, key=lambda x: (sim(x, 'noslip_iterations', 0), sim(x, 'impratio', 1.0)))
    why.append(f"friction_from start first, then the fewer noslip iterations or the lower impratio: {best['variant']}")
    return best['variant'], why


def parse_variant(text):
    name, _, js = text.partition('=')
    if not name or not js or name == 'base':
        raise argparse.ArgumentTypeError(f'--variant takes NAME=YAML (NAME not base), got {text!r}')
    over = yaml.safe_load(js)
    if not isinstance(over, dict):
        raise argparse.ArgumentTypeError(f'--variant {name}: the overrides must be a mapping, got {js!r}')
    return name, over


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--campaign', default='results/published/comparison', help='a comparison campaign folder')
    ap.add_argument('--rules', nargs='+', default=None, help="rule sets (default: the campaign's)")
    ap.add_argument('--per-stratum', type=int, default=20, help='solutions per stratum and rule set')
    ap.add_argument('--seed', type=int, default=0)
    ap.add_argument('--variant', type=parse_variant, action='append', default=[])
    ap.add_argument('--jobs', type=int, default=1)
    ap.add_argument('--out', default=None, help='also write the JSON lines and every episode here')
    args = ap.parse_args(argv)
    camp_dir = os.path.abspath(args.campaign)
    camp = campaign.create_or_load(camp_dir, None)
    rules = args.rules or campaign.rule_sets_of(campaign.settings(camp))
    f_max = float(camp['config']['scenario']['max_time'])
    variants = [('base', {})] + list(args.variant)
    jobs, t_long = plan(camp_dir, rules, args.per_stratum, args.seed, f_max)
    rows = {name: [] for name, _ in variants}
    t0 = time.time()
    ctx = multiprocessing.get_context('spawn')
    with ctx.Pool(args.jobs, initializer=_init, initargs=(camp_dir, variants)) as pool:
        for k, (rule, stratum, by) in enumerate(pool.imap(run_job, [(r, s, e, t_long) for r, s, e in jobs])):
            for name, row in by.items():
                rows[name].append(row)
            print(f'{k + 1}/{len(jobs)} {rule} {stratum}: ' + ', '.join(f'{n} {_show(r)}' for n, r in by.items()),
                  flush=True)
    lines = [summary(n, o, rows[n], rows['base'], f_max, t_long) for n, o in variants]
    for line in lines:
        print(json.dumps(line))
    chosen = None
    if len(variants) > 1:
        chosen, why = choose(lines)
        print(f'chosen by the rule of doc/fidelity.md: {chosen} (' + '; '.join(why) + ')')
        chosen = {'variant': chosen, 'why': why}
    if args.out:
        with open(args.out, 'w') as f:
            json.dump({'campaign': args.campaign, 'rules': rules, 'per_stratum': args.per_stratum, 'seed': args.seed,
                       'jobs': args.jobs, 'wall_s': round(time.time() - t0, 1), 'summary': lines, 'chosen': chosen,
                       'episodes': rows},
                      f, indent=1)


if __name__ == '__main__':
    main()
