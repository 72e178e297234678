#!/usr/bin/env python3
"""Learning curves of the reflex per kind of training data, at equal episode budgets, on held-out situations.

    .venv/bin/python bench/reflex_curves.py --out results/reflex --grid-sets 1000:20 1001:20 \
        --train-situations 40 --train-seed 100 --heldout 1010:20 1011:20 1012:20 1013:20 \
        --budgets 5000 10000 20000 40000 --seeds 3 --store results/published/reflex/store --jobs 2

Three training sets: ``grids`` (every contact of the ``--grid-sets`` situations' 11 x 11 and 4^4 grids, the
labels D-Reflex trained on; under ``--grid-config`` if they ran under another configuration of the same
task), ``archives`` (the evaluation logs of MTMB-MAP-Elites experiments on
``--train-situations`` situations from seed ``--train-seed`` on, ``--chunk`` a run, ``--evals-per-task`` a
task: the dataset the paper proposes) and ``both`` (the two, their situations in turns). For each, at each
``--budgets`` number of simulated training episodes (the longest prefix of its situations within it), the
model is trained with ``--seeds`` classifier seeds and measured on the ``--heldout`` situations' 21 x 21 and
4^4 grids (:mod:`mtmb_ros.studies.reflex.heldout`: D-Reflex's rule, the wider one, both hands). The recipe is fixed
(``--estimator``, ``--view``, ``--ensemble``, ``--hand-rule``: the one chosen on training situations by
bench/policy_cv.py); the held-out grids are read from the store and never used for a choice. What the store
lacks of the training data is simulated (and added to it); held-out situations it lacks are left out and
listed (bench/policy_grids.py makes them); ``--simulate-only`` fills the store's training data and stops,
before any held-out grid is read. Writes ``<out>/curves-<kind>.json``, prints a table and a JSON
line per kind; ``--save-models DIR`` keeps each kind's model of the largest budget (seed 0); ``--publish DIR``
copies the curves, their plot (``curves.png``), those models and a provenance record (command, commit, date,
wall time) there.
"""

import argparse
import copy
import datetime
import json
import os
import shutil
import sys
import time

import numpy as np

from mtmb_ros.reflex import candidates as cand
from mtmb_ros.reflex import data, model, training
from mtmb_ros.studies.comparison.reproduction import git_commit
from mtmb_ros.studies.reflex import curves, evaluation, heldout, store
from mtmb_ros.studies.reflex.bench_args import seed_pairs
from mtmb_ros.studies.reflex.bench_data import grid_records, training_set, worker_pool

KINDS = ('grids', 'archives', 'both')
GOAL = 75.0          # % of D-Reflex-avoidable falls avoided, D-Reflex's figure


def parse(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    p.add_argument('--out', default='results/reflex')
    p.add_argument('--grid-sets', nargs='*', default=[], metavar='SEED:N', help='dense training grids')
    p.add_argument('--train-situations', type=int, default=0, help='situations of the training archives')
    p.add_argument('--train-seed', type=int, default=100)
    p.add_argument('--chunk', type=int, default=5, help='situations per MTMB-MAP-Elites training run')
    p.add_argument('--evals-per-task', type=int, default=125)
    p.add_argument('--heldout', nargs='+', default=[], metavar='SEED:N')
    p.add_argument('--budgets', nargs='+', type=int, default=[], help='training episodes of each point')
    p.add_argument('--seeds', type=int, default=3, help='classifier seeds of each point')
    p.add_argument('--grid', type=int, default=11, help='the training grids (right hand)')
    p.add_argument('--both-grid', type=int, default=4)
    p.add_argument('--heldout-grid', type=int, default=21, help="the held-out right-hand grid (D-Reflex's 21)")
    p.add_argument('--estimator', default='hgb')
    p.add_argument('--view', default='reach_wall')
    p.add_argument('--ensemble', type=int, default=5)
    p.add_argument('--hand-rule', default='right')
    p.add_argument('--smooth', type=float, nargs=2, default=[0.0, 0.0], metavar=('RIGHT', 'BOTH'),
                   help='neighbourhood sigmas in m of the ranking (mtmb_ros/reflex/robust.py; 0: none)')
    p.add_argument('--store', default='results/published/reflex/store', metavar='DIR')
    p.add_argument('--config', default='config/reflex.yaml')
    p.add_argument('--grid-config', metavar='YAML',
                   help='the configuration the training grids ran under, if not --config (the store keys them by it)')
    p.add_argument('--jobs', type=int, default=2)
    p.add_argument('--save-models', metavar='DIR')
    p.add_argument('--publish', metavar='DIR', help='copy the curves, the saved models and a provenance record there')
    p.add_argument('--analytic', action='store_true', help='the analytic family (tooling check, not a result)')
    p.add_argument('--simulate-only', action='store_true',
                   help='simulate what the store lacks of the training data, then stop (reads no held-out grid)')
    args = p.parse_args(argv)
    args.grid_sets, args.heldout = seed_pairs(p, '--grid-sets', args.grid_sets), seed_pairs(p, '--heldout',
                                                                                            args.heldout)
    if not args.grid_sets and not args.train_situations:
        p.error('give --grid-sets, --train-situations or both')
    if not args.simulate_only and not (args.heldout and args.budgets):
        p.error('give --heldout and --budgets (or --simulate-only)')
    if args.seeds < 1 or min(args.budgets, default=1) < 1:
        p.error('--seeds and --budgets must be >= 1')
    if not all(0 <= v < 1 for v in args.smooth):
        p.error(f'--smooth takes two sigmas in metres in [0, 1), got {args.smooth}')
    args.train_folders = None
    return args


def training_sets(args, family, gfam, pool, grids):
    """Return the training set of each kind there is data for, with its situations in curve order.

    ``gfam`` is the family the training grids ran under (:func:`grid_family`).
    """
    sets = {}
    if args.grid_sets:
        recs = [r for seed, n in args.grid_sets for r in grid_records(args, gfam, pool, seed, n, 'grid training')]
        sets['grids'] = data.from_grid_records(recs, grids, family.feature_names(), family.name)
    if args.train_situations:
        sets['archives'] = training_set(args, family, pool)[0]
    out = {k: (ts, ts.situations()) for k, ts in sets.items()}
    if len(sets) == 2:
        ts = data.merge([sets['grids'], sets['archives']])
        keys = [{s.groups[g] for g in s.situations()} for s in (sets['grids'], sets['archives'])]
        by_kind = [[g for g in ts.situations() if ts.groups[g] in k] for k in keys]
        out['both'] = (ts, curves.interleave(by_kind))
    return out


def grid_family(args, family):
    """Return the family the training grids ran under: ``--grid-config``'s, which must pose the same task."""
    if not args.grid_config:
        return family
    other = evaluation.Family(family.name, args.grid_config)
    same = all(np.array_equal(cand.grid(h, other.cfg.scenario, n), cand.grid(h, family.cfg.scenario, n))
               for h, n in (('right', args.grid), ('both', args.both_grid)))
    if not same or other.feature_names() != family.feature_names() or other.f_max != family.f_max:
        raise SystemExit(f'--grid-config {args.grid_config}: another task than --config {args.config} (grids, '
                         'features or f_max differ)')
    return other


def held_out(args, family):
    """Return the held-out situations of the store (a :class:`HeldOut`), those it lacks, and their order."""
    recs, missing = [], []
    for seed, n in args.heldout:
        got = store.read(args.store, family.key(), seed, args.heldout_grid, args.both_grid)
        recs += [got[i] for i in range(n) if i in got]
        missing += [[seed, i] for i in range(n) if i not in got]
    sc = family.cfg.scenario
    grids = cand.grid('right', sc, args.heldout_grid), cand.grid('both', sc, args.both_grid)
    order = [[int(r['seed']), int(r['situation'])] for r in recs]     # the picks' order in the output
    return heldout.HeldOut.from_records(recs, *grids, args.heldout_grid), missing, order


def curve(args, ts, order, grids, held):
    """Return the points of one training set: per budget, each classifier seed's held-out measures."""
    points, below = curves.budget_points(curves.group_episodes(ts, order), args.budgets)
    how = {'estimator': args.estimator, 'view': args.view, 'ensemble': args.ensemble, 'hand_rule': args.hand_rule,
           'smoothing': dict(zip(data.HANDS, args.smooth)), 'solutions': False}
    last, done = None, {}
    for p in points:
        n = p['train_situations']
        if n in done:                  # a budget past the data: the same prefix as the point before
            p['seeds'], p['mean_pct'] = done[n]
            continue
        runs = []
        for s in range(args.seeds):
            m = training.train(ts.subset(order[:p['train_situations']]), grids, seed=s,
                               extra_meta={'train_situations': p['train_situations']}, **how)
            chosen = heldout.picks(m, held)
            runs.append({'seed': s, 'measures': heldout.measure(held, chosen), 'picks': heldout.encode(chosen)})
            last = m if s == 0 else last
        p['seeds'] = runs
        p['mean_pct'] = {k: (float(np.mean([r['measures'][k]['pct'] for r in runs]))
                             if runs[0]['measures'][k]['pct'] is not None else None) for k in heldout.MEASURES}
        done[n] = p['seeds'], p['mean_pct']
    return points, below, last


def fits(points):
    """Return, per measure, the log-linear fit of the seeds' mean share against training episodes (GOAL %)."""
    distinct = list({p['train_situations']: p for p in points}.values())
    return {m: curves.log_fit([p['train_episodes'] for p in distinct], [p['mean_pct'][m] for p in distinct], GOAL)
            if all(p['mean_pct'][m] is not None for p in distinct) else None for m in heldout.MEASURES}


def main(argv=None):
    args = parse(argv)
    t0 = time.perf_counter()
    family = evaluation.Family('analytic' if args.analytic else 'talos', args.config)
    sc = family.cfg.scenario
    grids = {'right': cand.grid('right', sc, args.grid), 'both': cand.grid('both', sc, args.both_grid)}
    gfam = grid_family(args, family)
    os.makedirs(args.out, exist_ok=True)
    if args.simulate_only:
        with model.one_thread(), worker_pool(args.jobs) as pool:
            sets = training_sets(args, family, gfam, pool, grids)
        for kind, (ts, order) in sets.items():
            print(f'{kind}: {len(order)} situations, {int(sum(curves.group_episodes(ts, order)))} episodes')
        return
    held, missing, order_of = held_out(args, family)
    if not len(held):
        raise SystemExit(f'no held-out situation of {args.heldout} in the store {args.store}: '
                         'make them with bench/policy_grids.py first')
    with model.one_thread(), worker_pool(args.jobs) as pool:
        sets = training_sets(args, family, gfam, pool, grids)
    lines, rows = [], []
    with model.one_thread():
        for kind in KINDS:
            if kind not in sets:
                continue
            ts, order = sets[kind]
            points, below, last = curve(args, ts, order, grids, held)
            row = {'bench': 'reflex_curves', 'kind': kind, 'key': family.key(), 'family': family.name,
                   'grid_key': gfam.key() if kind != 'archives' else None,
                   'heldout': [list(s) for s in args.heldout], 'heldout_situations': len(held), 'missing': missing,
                   'heldout_order': order_of,
                   'recipe': {k: getattr(args, k) for k in ('estimator', 'view', 'ensemble', 'hand_rule', 'smooth')},
                   'train_situations': len(order), 'train_episodes': int(sum(curves.group_episodes(ts, order))),
                   'budgets_below_one_situation': below, 'fit': fits(points), 'points': points}
            with open(os.path.join(args.out, f'curves-{kind}.json'), 'w') as f:
                json.dump(row, f, indent=1)
            rows.append(row)
            if args.save_models and last is not None:
                # It picks among the grids its held-out figures were counted on (D-Reflex's 21 x 21 and 4^4).
                last.candidates = {'right': held.right_grid, 'both': held.both_grid}
                os.makedirs(args.save_models, exist_ok=True)
                last.save(os.path.join(args.save_models, f'reflex-{kind}.joblib'))
            fit = row['fit']['dreflex']
            if fit:
                print(f"{kind:8s} D-Reflex's rule: {fit['points_per_doubling']:+.1f} points per doubling, {GOAL:g}% at "
                      f"{fit['size_at_goal'] or 'never'} episodes on the log-linear line", flush=True)
            for p in points:
                print(f"{kind:8s} {p['train_episodes']:7d} episodes ({p['train_situations']:3d} situations): "
                      + ', '.join(f"{k} {v:.1f}%" for k, v in p['mean_pct'].items() if v is not None), flush=True)
            lines.append(json.dumps(copy.deepcopy({k: v for k, v in row.items() if k != 'points'})))
    for line in lines:
        print(line)
    if rows:
        from mtmb_ros.studies.reflex.curve_plot import plot_reflex_curves
        plot_reflex_curves(rows, os.path.join(args.out, 'curves.png'))
    if args.publish:
        publish(args, [json.loads(x)['kind'] for x in lines], time.perf_counter() - t0)


def publish(args, kinds, seconds):
    """Copy the curves of ``kinds`` and their saved models into ``args.publish``, and record how they were made."""
    os.makedirs(args.publish, exist_ok=True)
    shutil.copy(os.path.join(args.out, 'curves.png'), args.publish)
    for kind in kinds:
        shutil.copy(os.path.join(args.out, f'curves-{kind}.json'), args.publish)
        for ext in ('.joblib', '.joblib.json'):
            src = os.path.join(args.save_models or '', f'reflex-{kind}{ext}')
            if args.save_models and os.path.exists(src):
                shutil.copy(src, args.publish)
    sha, dirty = git_commit()
    record = {'command': ' '.join(['python', 'bench/reflex_curves.py'] + sys.argv[1:]), 'commit': sha,
              'dirty': dirty, 'date': datetime.date.today().isoformat(), 'wall_minutes': round(seconds / 60, 1),
              'kinds': kinds}
    with open(os.path.join(args.publish, 'provenance.json'), 'w') as f:
        json.dump(record, f, indent=1)
    print(f'published to {args.publish}')


if __name__ == '__main__':
    main()
