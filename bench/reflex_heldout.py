#!/usr/bin/env python3
"""Reflex models on held-out situations: D-Reflex's measure, the wider one and both hands, with 95% intervals.

    .venv/bin/python bench/policy_grids.py --out results/reflex --sets 1010:20 1011:20 1012:20 1013:20 \
        --grid 21 --both-grid 4 --store results/published/reflex/store --config config/reflex.yaml --jobs 2
    .venv/bin/python bench/reflex_heldout.py --model A.joblib B.joblib --sets 1010:20 1011:20 1012:20 1013:20

Reads each held-out situation's 21 x 21 right-hand and B^4 both-hands grids from the outcome store (nothing
is simulated), asks each model for its contacts among them once, and prints per model the three measures of
:mod:`mtmb_ros.studies.reflex.heldout` (pooled over the seeds and per seed) and one JSON line
``{"bench": "reflex_heldout", ...}`` with every situation's picks, so that the figures recount from the store.
A situation missing from the store is listed and left out.
"""

import argparse
import json
import os

from mtmb_ros.reflex import candidates as cand
from mtmb_ros.reflex import model
from mtmb_ros.studies.reflex import evaluation, heldout, store
from mtmb_ros.studies.reflex.bench_args import seed_pairs


def parse(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    p.add_argument('--model', nargs='+', required=True, help='reflex model files (bench/policy.py --save-model)')
    p.add_argument('--sets', nargs='+', required=True, metavar='SEED:N', help='situations 0..N-1 of seed SEED')
    p.add_argument('--store', default='results/published/reflex/store', metavar='DIR')
    p.add_argument('--config', default='config/reflex.yaml', metavar='YAML',
                   help="the configuration the store's episodes were simulated with (its folders' key)")
    p.add_argument('--grid', type=int, default=21, help="the right-hand grid (D-Reflex's 21)")
    p.add_argument('--both-grid', type=int, default=4)
    p.add_argument('--out', help='also write the JSON lines to this file')
    args = p.parse_args(argv)
    args.sets = seed_pairs(p, '--sets', args.sets)
    return args


def load(args, family):
    """Return the held-out records by seed, and the (seed, situation) pairs the store lacks."""
    by_seed, missing = {}, []
    for seed, n in args.sets:
        recs = store.read(args.store, family.key(), seed, args.grid, args.both_grid)
        by_seed[seed] = [recs[i] for i in range(n) if i in recs]
        missing += [[seed, i] for i in range(n) if i not in recs]
    return by_seed, missing


def main(argv=None):
    args = parse(argv)
    family = evaluation.Family('talos', args.config)
    sc = family.cfg.scenario
    grids = cand.grid('right', sc, args.grid), cand.grid('both', sc, args.both_grid)
    by_seed, missing = load(args, family)
    held = {s: heldout.HeldOut.from_records(r, *grids, args.grid) for s, r in by_seed.items() if r}
    rows = []
    with model.one_thread():
        for path in args.model:
            m = model.load_model(path)
            chosen = {s: heldout.picks(m, h) for s, h in held.items()}
            pooled = heldout.HeldOut.from_records([r for s in held for r in by_seed[s]], *grids, args.grid)
            row = {'bench': 'reflex_heldout', 'model': os.path.basename(path), 'key': family.key(),
                   'grid': args.grid, 'both_grid': args.both_grid, 'sets': [list(s) for s in args.sets],
                   'missing': missing, 'measures': heldout.measure(pooled, [c for s in held for c in chosen[s]]),
                   'per_seed': {str(s): heldout.measure(held[s], chosen[s]) for s in held},
                   'picks': {str(s): [dict(c, situation=r['situation']) for c, r in zip(chosen[s], by_seed[s])]
                             for s in held}}
            rows.append(row)
            print(f"{row['model']}: {len(pooled)} held-out situations ({len(missing)} missing from the store)")
            for name, v in row['measures'].items():
                print(f"  {name:8s} {v['hits']:3d} of {v['avoidable']:3d} avoidable: {v['pct']}% {v['ci95']} "
                      f"(a random contact {v['random_pct']}%)")
    lines = [json.dumps(r) for r in rows]
    for line in lines:
        print(line)
    if args.out:
        with open(args.out, 'w') as f:
            f.write('\n'.join(lines) + '\n')


if __name__ == '__main__':
    main()
