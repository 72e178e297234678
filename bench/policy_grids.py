#!/usr/bin/env python3
"""Simulate the dense grids of reflex situation sets alone, into bench/policy.py's cache and the outcome store.

    nice -n 19 .venv/bin/python bench/policy_grids.py --out results/policy --sets 1000:20 1001:14 \
        --store results/published/reflex/store --config config/reference-c98cd11.yaml --jobs 2

The grids are the costly part of the reflex benchmark (about five core-minutes a Talos situation): the held-out
and validation situations and the dense training rows all need them. This runs just them, ``--jobs`` at a time,
exactly as bench/policy.py does (mtmb_ros/studies/reflex/bench_data.py's ``grid_records``: same cache, same store), so
that a later bench/policy.py run finds them. Every situation simulated is added to ``--store`` at once
(mtmb_ros/studies/reflex/store.py), so a run that is stopped loses at most the situations in flight. It prints a line
per situation and one JSON line. ``--both-grid 0`` simulates the right-hand grid alone; ``--grid 21`` is
D-Reflex's (the held-out grids of bench/reflex_heldout.py and bench/reflex_curves.py).
"""

import argparse
import json
import time

import yaml

from mtmb_ros.studies.reflex import evaluation
from mtmb_ros.studies.reflex.bench_args import seed_pairs
from mtmb_ros.studies.reflex.bench_data import grid_records, worker_pool


def parse(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    p.add_argument('--out', default='results/policy', help="bench/policy.py's working folder")
    p.add_argument('--sets', nargs='+', required=True, metavar='SEED:N', help='situations 0..N-1 of seed SEED')
    p.add_argument('--grid', type=int, default=11)
    p.add_argument('--both-grid', type=int, default=4, help='0: the right-hand grid alone (e.g. --grid 21)')
    p.add_argument('--store', default=None, metavar='DIR', help='outcome store read first and added to')
    p.add_argument('--jobs', type=int, default=2)
    p.add_argument('--config', default=None)
    p.add_argument('--set', default=None, help='YAML mapping of config sections overriding the config')
    p.add_argument('--analytic', action='store_true', help='the analytic family (tooling check, not a result)')
    args = p.parse_args(argv)
    args.sets = seed_pairs(p, '--sets', args.sets)
    if min(n for _, n in args.sets) < 1 or args.grid < 2 or args.both_grid == 1 or args.both_grid < 0:
        p.error('--sets needs N >= 1, --grid >= 2 and --both-grid 0 (the right-hand grid alone) or >= 2')
    return args


def main(argv=None):
    args = parse(argv)
    t0 = time.perf_counter()
    overrides = yaml.safe_load(args.set) if args.set else {}
    family = evaluation.Family('analytic' if args.analytic else 'talos', args.config, overrides or {})
    row = {'bench': 'policy_grids', 'family': family.name, 'key': family.key(), 'grid': args.grid,
           'both_grid': args.both_grid, 'sets': []}
    with worker_pool(args.jobs) as pool:
        for seed, n in args.sets:
            recs = grid_records(args, family, pool, seed, n, 'grid')
            row['sets'].append({'seed': seed, 'situations': n, 'episodes': sum(r['episodes'] for r in recs),
                                'avoidable': sum(any(r['right']) or any(r['both']) for r in recs),
                                'core_minutes': round(sum(r['seconds'] for r in recs) / 60, 1)})
    row['minutes'] = round((time.perf_counter() - t0) / 60, 1)
    print(json.dumps(row))


if __name__ == '__main__':
    main()
