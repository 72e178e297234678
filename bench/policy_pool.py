#!/usr/bin/env python3
"""Pool held-out sets of the learned reflex: the share of all their avoidable falls avoided, with its test.

    .venv/bin/python bench/policy_pool.py \
        <dir>/policy-test1008.json <dir>/policy-test1009.json

Each file is a ``policy.json`` of bench/policy.py (with ``per_situation``: what saved each avoidable situation).
The files must be of one model configuration on different held-out seeds. It prints, per file and pooled, the
learned (best of) and most frequent contact shares with 95% Wilson intervals, and McNemar's exact paired test
over the pooled situations; the random contact's pooled share is the average of the sets' weighted by their
avoidable situations. It pools the learning curves too (the sizes every set has) and fits the pooled best-of
share against log2 of the training situations: the points gained per doubling, and where that line reaches
D-Reflex's 75% (an extrapolation for planning a larger dataset, not a prediction). When the sets flag D-Reflex's
test sets per situation, their pooled shares too (``dreflex``: its 3 x 3 window; ``patch``: its 15 cm). Then one
JSON line ``{"bench": "policy_pool", ...}``. ``--from SEED:K`` pools only those seeds' situations K and after
(the earlier ones held out before): then without the random share and the curve, which are of whole sets.
"""

import argparse
import json
import os

from mtmb_ros.studies.reflex import curves
from mtmb_ros.studies.reflex.bench_args import seed_map
from mtmb_ros.studies.reflex.policy_report import pct, spread, uncertainty

SAME = ('train_situations', 'train_episodes', 'grid', 'both_grid', 'grid_validation')
GOAL_PCT = 75.0     # D-Reflex's share of the avoidable falls avoided


def _count(share_pct, n):
    """Return the situations behind a share rounded to 0.1% of ``n`` (exact while ``n`` < 500)."""
    return int(round(share_pct * n / 100.0))


def pooled_curve(rows):
    """Return the learning curve pooled over the sets (sizes all of them have) and its log-linear fit.

    The fit is a least-squares line of the pooled best-of share against log2(training situations), with three
    sizes or more; ``situations_at_goal`` is where it reaches ``GOAL_PCT`` (None when it does not rise).
    """
    sizes = sorted(set.intersection(*({c['train_situations'] for c in r.get('learning_curve', [])} for r in rows)))
    total = sum(r['avoidable'] for r in rows)
    curve = []
    for n in sizes:
        at = [next(c for c in r['learning_curve'] if c['train_situations'] == n) for r in rows]
        saved = {k: sum(_count(c[k], r['avoidable']) for c, r in zip(at, rows)) for k in ('right', 'both', 'best_of')}
        curve.append({'train_situations': n, **{k: pct(v, total) for k, v in saved.items()}})
    fit = curves.log_fit([c['train_situations'] for c in curve], [c['best_of'] for c in curve], GOAL_PCT)
    if fit is not None:
        fit['situations_at_goal'] = fit.pop('size_at_goal')
    return curve, fit


def pool(rows, start=None):
    """Return the pooled comparison of ``policy.json`` rows; raise ValueError if they cannot be pooled.

    ``start`` ({seed: K}) keeps only the situations K and after of those seeds (the earlier ones were held out
    before, under another recipe). The random contact's share and the learning curves are of whole sets, so a
    pool with ``start`` has neither.
    """
    if not rows:
        raise ValueError('nothing to pool')
    start = {int(k): int(v) for k, v in (start or {}).items()}
    unknown = set(start) - {r.get('test_seed') for r in rows}
    if unknown:
        raise ValueError(f'--from names seeds that no set holds: {sorted(unknown)}')
    for r in rows:
        if 'per_situation' not in r:
            raise ValueError(f"the held-out set of seed {r.get('test_seed')} has no per_situation outcomes: rerun "
                             'bench/policy.py (it reads its cache)')
        for k in SAME:
            if r.get(k) != rows[0].get(k):
                raise ValueError(f"{k} differs between the sets ({rows[0].get(k)} and {r.get(k)}): not one model")
    seeds = [r['test_seed'] for r in rows]
    if len(set(seeds)) < len(seeds):
        raise ValueError(f'a held-out seed appears twice: {seeds}')
    if start:
        rows = [{**r, 'test_situations': r['test_situations'] - start.get(r['test_seed'], 0),
                 'per_situation': [p for p in r['per_situation'] if p['situation'] >= start.get(r['test_seed'], 0)]}
                for r in rows]
    learned = [p['learned'] for r in rows for p in r['per_situation']]
    frequent = [p['frequent'] for r in rows for p in r['per_situation']]
    n = len(learned)
    random = sum(r['random_pct'] * r['avoidable'] for r in rows) / n if n and not start else None
    curve, fit = pooled_curve(rows) if not start else ([], None)
    # The full-size model's other classifier seeds, pooled the same way, when every set has them.
    counts = {len(p.get('learned_by_seed', [])) for r in rows for p in r['per_situation']}
    seeds_spread = None
    if len(counts) == 1 and min(counts) > 1 and n:
        seeds_spread = spread([pct(sum(p['learned_by_seed'][k] for r in rows for p in r['per_situation']), n)
                               for k in range(min(counts))])
    shares = {flag: pooled_subset(rows, flag) for flag in DREFLEX_FLAGS}
    return {'bench': 'policy_pool', 'test_seeds': seeds, 'test_situations': sum(r['test_situations'] for r in rows),
            'avoidable': n, 'learned_pct': pct(sum(learned), n), 'frequent_pct': pct(sum(frequent), n),
            'random_pct': round(random, 1) if random is not None else None, **uncertainty(learned, frequent),
            'learning_curve': curve, 'curve_fit': fit, 'seed_spread': seeds_spread,
            **({'dreflex': shares} if any(shares.values()) else {}),    # files without the flags: as before
            **({'from': {str(k): v for k, v in sorted(start.items())}} if start else {})}


DREFLEX_FLAGS = ('dreflex', 'patch')     # bench/policy.py's D-Reflex test sets: its 3 x 3 window, its 15 cm


def pooled_subset(rows, flag):
    """Return the pooled shares over the avoidable situations flagged ``flag`` (None if a set lacks the flag)."""
    per = [p for r in rows for p in r['per_situation']]
    if not per or any(flag not in p for p in per):
        return None
    ks = [p for p in per if p[flag]]
    return {'avoidable': len(ks), 'right_pct': pct(sum(p['right'] for p in ks), len(ks)),
            'best_of_pct': pct(sum(p['learned'] for p in ks), len(ks)),
            'frequent_pct': pct(sum(p['frequent'] for p in ks), len(ks)),
            'right_ci95': uncertainty([p['right'] for p in ks], [])['best_of_ci95']}


def parse(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    p.add_argument('files', nargs='+', help='policy.json files of bench/policy.py')
    p.add_argument('--from', dest='start', nargs='*', default=[], metavar='SEED:K',
                   help="pool only seed SEED's situations K and after (the earlier ones seen before)")
    args = p.parse_args(argv)
    args.start = seed_map(p, '--from', args.start)
    return p, args


def main(argv=None):
    p, args = parse(argv)
    rows = []
    for f in args.files:
        with open(f) as fh:
            rows.append(json.load(fh))
    try:
        out = pool(rows, args.start)
    except ValueError as e:
        p.error(str(e))
    for f, r in zip(args.files, rows):
        u = r['uncertainty']
        print(f"seed {r['test_seed']}: {r['avoidable']} avoidable; learned {r['avoided_pct_of_avoidable']['best_of']} "
              f"{u['best_of_ci95']}, most frequent {r['frequent_pct']} {u['frequent_ci95']}, random "
              f"{r['random_pct']}; saved by one only {u['learned_only']} / {u['frequent_only']} "
              f"({os.path.basename(f)})")
    if args.start:
        print('pooled over ' + ', '.join(f"seed {s}'s situations {k} and after" for s, k in args.start.items()) +
              ' (whole sets only for the others; no random share nor learning curve)')
    print(f"pooled: {out['avoidable']} avoidable of {out['test_situations']}; learned {out['learned_pct']} "
          f"{out['best_of_ci95']}, most frequent {out['frequent_pct']} {out['frequent_ci95']}, random "
          f"{out['random_pct']}; saved by one only {out['learned_only']} / {out['frequent_only']}, paired exact p "
          f"{out['paired_p']}")
    if out['learning_curve']:
        print('pooled learning curve (best of, % of the avoidable): ' + ', '.join(
            f"{c['train_situations']} situations: {c['best_of']}" for c in out['learning_curve']))
    sp = out['seed_spread']
    if sp:
        print(f"pooled over {sp['seeds']} classifier seeds: {sp['best_of']}; median {sp['median']}, range "
              f"{sp['min']}-{sp['max']}")
    for flag, name in zip(DREFLEX_FLAGS, ("a 3 x 3 grid window", "D-Reflex's 15 cm patch")):
        d = out.get('dreflex', {}).get(flag)
        if d:
            print(f"D-Reflex's avoidable ({name}): {d['avoidable']}; learned right hand {d['right_pct']} "
                  f"{d['right_ci95']}, best of {d['best_of_pct']}; most frequent {d['frequent_pct']}")
    fit = out['curve_fit']
    if fit:
        print(f"log-linear fit: {fit['points_per_doubling']} points per doubling of the training situations; "
              f"{fit['goal_pct']}% at {fit['situations_at_goal']} situations (an extrapolation)")
    print(json.dumps(out))


if __name__ == '__main__':
    main()
