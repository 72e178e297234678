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

from mtmb_ros.reflex import candidates as cand
from mtmb_ros.reflex import model
from mtmb_ros.studies.reflex import evaluation
from mtmb_ros.studies.reflex.bench_args import parse_policy, seed_pairs
from mtmb_ros.studies.reflex.bench_data import grid_records, training_set, worker_pool
from mtmb_ros.studies.reflex.recipes_cv import CrossValidation, frequent_grid_contacts, print_table, recipes

__all__ = ['frequent_grid_contacts', 'main', 'parse', 'recipes']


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
    cv = CrossValidation(args, family, grids, archives, sets)      # mtmb_ros/studies/reflex/recipes_cv.py
    for held in sets:
        cv.hold_out(held)
    row = cv.row(round((time.perf_counter() - t0) / 60, 1))
    print_table(row, len(sets))
    with open(os.path.join(args.out, 'policy_cv.json'), 'w') as f:
        json.dump(row, f, indent=1)
    print(json.dumps(row))


if __name__ == '__main__':
    main()
