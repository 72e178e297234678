#!/usr/bin/env python3
"""Which training recipe of the reflex saves the most: leave one dense-grid seed out, on the grids' own situations.

    .venv/bin/python bench/policy_cv.py --out results/policy --train-situations 150 \
        --grids 1000:20 1001:14 1002:20 1003:20 1004:20

The training archives of bench/policy.py (read from ``--out``, resumed or run like there) and the dense grids
of situation sets ``--grids SEED:N`` (its cache; simulated when missing). For each grid seed in turn, every
recipe is trained on the archives and the other seeds' grids (a row per grid contact) and picks, on each of
the held-out seed's situations, its right-hand and both-hands grid contacts; the grid says whether they save.
The recipes differ in what removes noise from the pick: one classifier seed or an ensemble of ``--ensemble``,
and ranking by the probability or by its neighbourhood mean (``--smooth``: :mod:`mtmb_ros.reflex.robust`).
It prints, per recipe, the avoidable situations of all the seeds that each contact saves, and one JSON line;
``dreflex_right`` is the right hand's share of the situations avoidable by D-Reflex's rule (a contact whose 3 x 3
grid neighbourhood all saves: :func:`mtmb_ros.reflex.candidates.robust_cells`), the denominator of its 75%;
``dreflex_best_of`` the offered contact's (either hand set) share of them; ``patch_*`` the same over the
situations with a saving block of D-Reflex's physical size (its window spans 15 cm: 2 x 2 cells of 11 x 11).
Each recipe's ``picks`` hold, per held-out situation, both hand sets' chosen probability and outcome, for
judging hand rules after the run.
``--train-situations 0`` trains on the dense grids alone. ``--curve K`` trains each fold on nested shares k/K of
the other seeds' grid situations too (one fixed random order, so each share mixes the seeds): how the held-out
share grows with the dense situations, to plan how many more to simulate.
This chooses a recipe; the figure of the chosen one belongs to a seed none of this has seen (bench/policy.py).
"""

import argparse
import json
import os
import time

import numpy as np

from mtmb_ros.reflex import candidates as cand
from mtmb_ros.reflex import data, model
from mtmb_ros.studies.reflex import evaluation
from mtmb_ros.studies.reflex.bench_args import parse_policy, seed_pairs
from mtmb_ros.studies.reflex.bench_data import grid_records, training_set, worker_pool
from mtmb_ros.studies.reflex.policy_report import pct


def parse(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    p.add_argument('--out', default='results/policy', help="bench/policy.py's working folder")
    p.add_argument('--train-situations', type=int, default=150, help='archive situations (0: the dense grids alone)')
    p.add_argument('--evals-per-task', type=int, default=125)
    p.add_argument('--grids', nargs='+', required=True, metavar='SEED:N', help='dense-grid situation sets (>= 2)')
    p.add_argument('--grid', type=int, default=11)
    p.add_argument('--both-grid', type=int, default=4)
    p.add_argument('--view', default='reach_wall')
    p.add_argument('--estimator', default='hgb', choices=model.ESTIMATORS)
    p.add_argument('--ensemble', type=int, default=5)
    p.add_argument('--smooth', type=float, nargs=2, default=[0.1, 1 / 3], metavar=('RIGHT', 'BOTH'),
                   help='sigma in m of the smoothed recipes (1.5 sigma is a grid step: 0.15 m right, 0.5 m both)')
    p.add_argument('--curve', type=int, default=1,
                   help='learning-curve sizes: nested shares k/K of the training grid situations (1: all only)')
    p.add_argument('--jobs', type=int, default=1)
    p.add_argument('--store', default=None, metavar='DIR', help="bench/policy.py's outcome store, read and added to")
    p.add_argument('--config', default=None, metavar='YAML',
                   help="a config file (the published store's episodes: config/reference-c98cd11.yaml)")
    p.add_argument('--analytic', action='store_true', help='the analytic family (tooling check, not a result)')
    args = p.parse_args(argv)
    args.grids = seed_pairs(p, '--grids', args.grids)
    if len({s for s, _ in args.grids}) < 2 or min(n for _, n in args.grids) < 1 or args.ensemble < 2:
        p.error('--grids needs two seeds or more, each N >= 1, and --ensemble >= 2 (the recipes compare it with 1)')
    if args.curve < 1:
        p.error('--curve needs K >= 1')
    return args


def recipes(args):
    """Return the recipes compared: (name, ensemble, smoothing)."""
    smooth = dict(zip(data.HANDS, args.smooth))
    off = {h: 0.0 for h in data.HANDS}
    return [('one seed', 1, off), (f'{args.ensemble} seeds', args.ensemble, off), ('one seed, smoothed', 1, smooth),
            (f'{args.ensemble} seeds, smoothed', args.ensemble, smooth)]


def frequent_grid_contacts(recs):
    """Return {hands: grid index} of the contact saving the most of ``recs``, and the hand set saving more."""
    best = {h: int(np.argmax(np.sum([r[h] for r in recs], axis=0))) for h in data.HANDS}
    saves = {h: sum(r[h][best[h]] for r in recs) for h in data.HANDS}
    return best, max(data.HANDS, key=lambda h: (saves[h], h == 'right'))


def main(argv=None):
    args = parse(argv)
    t0 = time.perf_counter()
    threads = model.one_thread()     # noqa: F841 (kept for the run, as in bench/policy.py)
    # bench/policy.py's parse checks the grid seeds against the archive seeds; its held-out seed is unused here.
    bench = parse_policy(['--out', args.out, '--train-situations', str(args.train_situations), '--evals-per-task',
                          str(args.evals_per_task), '--grid', str(args.grid), '--both-grid', str(args.both_grid),
                          '--jobs', str(args.jobs), '--test-seed', str(max(s for s, _ in args.grids) + 1),
                          '--train-grids'] + [f'{s}:{n}' for s, n in args.grids] +
                         (['--analytic'] if args.analytic else []) + (['--store', args.store] if args.store else []))
    family = evaluation.Family('analytic' if args.analytic else 'talos', args.config)
    sc = family.cfg.scenario
    grids = {'right': cand.grid('right', sc, args.grid), 'both': cand.grid('both', sc, args.both_grid)}
    with worker_pool(bench.jobs) as pool:
        archives = [training_set(bench, family, pool)[0]] if args.train_situations else []
        sets = {seed: grid_records(bench, family, pool, seed, n, 'grid') for seed, n in args.grids}
    dense = {seed: data.from_grid_records(recs, grids, family.feature_names(), family.name)
             for seed, recs in sets.items()}
    shares = [k / args.curve for k in range(1, args.curve + 1)]
    # dreflex_right: right-hand saves among D-Reflex's avoidable situations (cand.robust_cells: its test set's rule)
    kinds = ('right', 'both', 'best_of', 'dreflex_right', 'dreflex_best_of', 'patch_right', 'patch_best_of')
    counts = {(f, name): {k: 0 for k in kinds} for f in shares for name, _, _ in recipes(args)}
    used = {f: [] for f in shares}          # training grid situations per fold, per curve share
    frequent = {k: 0 for k in kinds}   # the grid contact saving most
    avoidable = robust = patched = 0
    cells = cand.dreflex_patch_cells(sc, args.grid)     # D-Reflex's 15 cm patch in cells of this grid
    per_seed = {}           # the full-size recipes' saves on each held-out seed: folds a later check can read alone
    picks = {name: [] for name, _, _ in recipes(args)}   # per held-out situation: each hand set's P and outcome
    for held in sets:
        others = data.merge([d for s, d in dense.items() if s != held])
        # One fixed order of the other seeds' situations: the curve's subsets are nested and mix the seeds.
        order = np.random.default_rng(0).permutation(others.situations())
        av = [r for r in sets[held] if any(r['right']) or any(r['both'])]
        avoidable += len(av)
        robust_av = [cand.robustly_avoidable(r['right'], args.grid) for r in av]    # D-Reflex's rule, once
        robust += sum(robust_av)
        patch_av = [cand.patch_avoidable(r['right'], args.grid, cells) for r in av]
        patched += sum(patch_av)
        best, hands = frequent_grid_contacts([r for s, recs in sets.items() if s != held for r in recs])
        for r, rob, pat in zip(av, robust_av, patch_av):
            for which, h in (('right', 'right'), ('both', 'both'), ('best_of', hands)):
                hit = bool(r[h][best[h]])
                frequent[which] += hit
                if which != 'both':
                    frequent[f'dreflex_{which}'] += rob and hit
                    frequent[f'patch_{which}'] += pat and hit
        per_seed[held] = {'avoidable': len(av), 'dreflex_avoidable': sum(robust_av), 'patch_avoidable': sum(patch_av),
                          'saved': {}}
        for f in shares:
            n = max(1, round(len(order) * f))
            used[f].append(n)
            ts = data.merge(archives + [others.subset(order[:n])])
            for name, k, smooth in recipes(args):
                m = model.train(ts, grids, estimator=args.estimator, view=args.view, ensemble=k, smoothing=smooth,
                                solutions=False)
                before = dict(counts[f, name])
                for r, rob, pat in zip(av, robust_av, patch_av):
                    sel = m.select(r['features'])
                    pick = {'seed': held, 'situation': r['situation'], 'dreflex_avoidable': rob, 'patch_avoidable': pat}
                    for which, c in (('right', sel.right), ('both', sel.both), ('best_of', sel.best)):
                        at = np.abs(grids[c.hands] - np.asarray(c.command)).max(axis=1) < 1e-9
                        ok = bool(r[c.hands][int(np.flatnonzero(at)[0])])
                        counts[f, name][which] += ok
                        counts[f, name]['dreflex_right'] += ok and rob and which == 'right'
                        counts[f, name]['dreflex_best_of'] += ok and rob and which == 'best_of'
                        counts[f, name]['patch_right'] += ok and pat and which == 'right'
                        counts[f, name]['patch_best_of'] += ok and pat and which == 'best_of'
                        if which != 'best_of':
                            pick[which] = {'probability': round(float(c.probability), 4), 'saved': ok}
                    if f == 1.0:
                        picks[name].append(pick)
                if f == 1.0:
                    per_seed[held]['saved'][name] = {w: counts[f, name][w] - before[w] for w in before}
        print(f'seed {held} held out: {len(av)} avoidable; ' + ', '.join(
            f"{n} {counts[1.0, n]['best_of']}" for n, _, _ in recipes(args)) + ' (best of, running totals)',
            flush=True)
    curve = [{'share': f, 'grid_situations_per_fold': used[f], 'best_of_pct': {
        name: pct(counts[f, name]['best_of'], avoidable) for name, _, _ in recipes(args)}} for f in shares]
    of = {'right': avoidable, 'both': avoidable, 'best_of': avoidable, 'dreflex_right': robust,
          'dreflex_best_of': robust, 'patch_right': patched, 'patch_best_of': patched}
    row = {'bench': 'policy_cv', 'family': family.name, 'train_situations': args.train_situations,
           'grids': [list(g) for g in args.grids], 'view': args.view, 'estimator': args.estimator,
           'avoidable': avoidable, 'dreflex_avoidable': robust, 'patch_avoidable': patched, 'patch_cells': cells,
           'recipes': [
               {'recipe': name, 'ensemble': k, 'smoothing': smooth, 'saved': counts[1.0, name],
                'pct_of_avoidable': {w: pct(v, of[w]) for w, v in counts[1.0, name].items()},
                'picks': picks[name]} for name, k, smooth in recipes(args)], 'curve': curve,
           'frequent_grid_pct': {w: pct(frequent[w], of[w]) for w in kinds},
           'per_seed': {str(s): v for s, v in per_seed.items()},
           'minutes': round((time.perf_counter() - t0) / 60, 1)}
    print(f"\n{avoidable} avoidable situations over {len(sets)} grid seeds, each held out once; "
          f"{args.view} / {args.estimator}")
    print(f"{'recipe':28s} {'right %':>8s} {'both %':>8s} {'best of %':>9s}   right %, best of % of D-Reflex's "
          f"{robust} avoidable (3 x 3 window) and {patched} ({cells} x {cells} block: its 15 cm)")
    frequent_row = {'recipe': 'the grid contact saving most', 'pct_of_avoidable': row['frequent_grid_pct']}
    for r in [*row['recipes'], frequent_row]:
        p = r['pct_of_avoidable']
        print(f"{r['recipe']:28s} {p['right']:8.1f} {p['both']:8.1f} {p['best_of']:9.1f}   "
              f"{p['dreflex_right']}, {p['dreflex_best_of']}; {p['patch_right']}, {p['patch_best_of']}")
    if len(curve) > 1:
        print('learning curve (best of %; training grid situations per fold):')
        for c in curve:
            print(f"  {c['share']:.2f} ({'/'.join(map(str, c['grid_situations_per_fold']))}): " + ', '.join(
                f'{n} {v}' for n, v in c['best_of_pct'].items()))
    with open(os.path.join(args.out, 'policy_cv.json'), 'w') as f:
        json.dump(row, f, indent=1)
    print(json.dumps(row))


if __name__ == '__main__':
    main()
