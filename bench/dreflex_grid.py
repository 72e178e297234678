#!/usr/bin/env python3
"""D-Reflex's test set exactly: held-out situations on its 21 x 21 right-hand grid, and a reflex's picks there.

    .venv/bin/python bench/policy_grids.py --out <dir> --sets 1009:20 --grid 21 --both-grid 0 \
        --store results/published/policy/store --jobs 2                        # the fine grids (441 a situation)
    .venv/bin/python bench/dreflex_grid.py --model <dir>/reflex.joblib --sets 1009:20 \
        --store results/published/policy/store

D-Reflex (resibots/d-reflex, ``prepare_test_set``) counts a situation as avoidable when its 21 x 21 right-hand
map, min-pooled over 3 x 3 neighbours (7.5 cm x 6.25 cm cells there), keeps a saving cell, and scores its
network's best-scored contact of that grid. This reads, from the outcome store, each situation's fine
right-hand grid (``--grid``, both hands none) and its coarse grids (``--coarse`` x ``--coarse`` right, the
``--both-grid``^4 both-hands grid: bench/policy.py's), and reports:

- the coarse grid's points within the fine one (every other point of 21 is the 11 x 11 grid) and whether their
  outcomes agree: the simulation is deterministic, so a mismatch is a bug;
- D-Reflex's avoidable (its rule on the fine grid) and the share of them that the model's right-hand contact
  saves, picked among the coarse grid (as in bench/policy.py) and among the fine grid (as D-Reflex did);
- the avoidable by the wider rule (key ``issue_avoidable``: a contact of the coarse grids saves) without a
  saving 2 x 2 block of the coarse grid: how many of them the fine grid shows a robust cell for (under-sampled,
  not isolated), and the share of the fine neighbours (at one fine step) of their saving coarse contacts that
  save; and the situations that only contacts of the fine grid save (unavoidable on the coarse grids).

It prints a summary and one JSON line ``{"bench": "dreflex_grid", ...}``.
"""

import argparse
import json
import os

import numpy as np

from mtmb_ros.reflex import candidates as cand
from mtmb_ros.reflex import evaluation, model, store
from mtmb_ros.reflex.bench_args import seed_pairs


def parse(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    p.add_argument('--model', required=True, help='a reflex model file (bench/policy.py --save-model)')
    p.add_argument('--sets', nargs='+', required=True, metavar='SEED:N', help='situations 0..N-1 of seed SEED')
    p.add_argument('--store', default='results/published/policy/store', metavar='DIR')
    p.add_argument('--config', default='config/reference-c98cd11.yaml', metavar='YAML',
                   help="the configuration the store's episodes were simulated with (its folders' key)")
    p.add_argument('--grid', type=int, default=21, help="the fine right-hand grid (D-Reflex's 21)")
    p.add_argument('--coarse', type=int, default=11, help="bench/policy.py's right-hand grid")
    p.add_argument('--both-grid', type=int, default=4, help="bench/policy.py's both-hands grid")
    p.add_argument('--analytic', action='store_true', help='the analytic family (tooling check, not a result)')
    args = p.parse_args(argv)
    args.sets = seed_pairs(p, '--sets', args.sets)
    if args.coarse < 2 or (args.grid - 1) % (args.coarse - 1):
        p.error(f'the {args.coarse} x {args.coarse} grid is not within the {args.grid} x {args.grid} one '
                '(grid - 1 must be a multiple of coarse - 1)')
    return args


def neighbours_saving(fine, step, coarse_saving):
    """Return the share of the fine neighbours (one fine step away, 8 or fewer) of the coarse saving cells that save.

    ``fine`` is the (G, G) map, ``step`` the coarse cell in fine cells, ``coarse_saving`` (k, 2) coarse indices.
    """
    g = fine.shape[0]
    hits = total = 0
    for i, j in coarse_saving:
        fi, fj = i * step, j * step
        for di in (-1, 0, 1):
            for dj in (-1, 0, 1):
                a, b = fi + di, fj + dj
                if (di or dj) and 0 <= a < g and 0 <= b < g:
                    hits += bool(fine[a, b])
                    total += 1
    return hits, total


def compare(m, situations, fine_grid, coarse_grid, n_fine, n_coarse):
    """Return the comparison over ``situations``: (features, fine right map, coarse right map, coarse both map)."""
    step = (n_fine - 1) // (n_coarse - 1)
    out = {'situations': len(situations), 'mismatches': 0, 'dreflex_avoidable': 0, 'right_coarse_saved': 0,
           'right_fine_saved': 0, 'random_fine': [], 'issue_avoidable': 0, 'isolated': 0,
           'isolated_robust_on_fine': 0, 'isolated_neighbours': [0, 0], 'avoidable_on_fine_only': 0}
    for x, fine, coarse, both in situations:
        f = np.asarray(fine, dtype=bool).reshape(n_fine, n_fine)
        c = np.asarray(coarse, dtype=bool).reshape(n_coarse, n_coarse)
        out['mismatches'] += int((f[::step, ::step] != c).sum())
        out['avoidable_on_fine_only'] += bool(f.any() and not (c.any() or any(both)))
        if c.any() or any(both):
            out['issue_avoidable'] += 1
            if not cand.patch_avoidable(c.ravel(), n_coarse, 2):
                out['isolated'] += 1
                out['isolated_robust_on_fine'] += cand.robustly_avoidable(f.ravel(), n_fine)
                h, t = neighbours_saving(f, step, np.argwhere(c))
                out['isolated_neighbours'][0] += h
                out['isolated_neighbours'][1] += t
        if not cand.robustly_avoidable(f.ravel(), n_fine):
            continue
        out['dreflex_avoidable'] += 1
        out['random_fine'].append(float(f.mean()))
        for key, grid, n in (('right_coarse_saved', coarse_grid, n_coarse), ('right_fine_saved', fine_grid, n_fine)):
            pick = np.asarray(m.choose(x, 'right', grid).command)
            k = int(np.argmin(np.abs(grid - pick).max(axis=1)))
            out[key] += bool((f[::step, ::step] if n == n_coarse else f).ravel()[k])
    n = out['dreflex_avoidable']
    pct = (lambda a: round(100.0 * a / n, 1) if n else None)
    out['right_coarse_pct'], out['right_fine_pct'] = pct(out['right_coarse_saved']), pct(out['right_fine_saved'])
    out['random_fine_pct'] = round(100.0 * float(np.mean(out.pop('random_fine'))), 1) if n else None
    h, t = out['isolated_neighbours']
    out['isolated_neighbours_pct'] = round(100.0 * h / t, 1) if t else None
    return out


def main(argv=None):
    args = parse(argv)
    family = evaluation.Family('analytic' if args.analytic else 'talos', args.config)
    sc = family.cfg.scenario
    m = model.load_model(args.model)
    fine_grid, coarse_grid = cand.grid('right', sc, args.grid), cand.grid('right', sc, args.coarse)
    situations, used = [], []
    with model.one_thread():
        for seed, n in args.sets:
            fine = store.read(args.store, family.key(), seed, args.grid, 0)
            coarse = store.read(args.store, family.key(), seed, args.coarse, args.both_grid)
            for i in range(n):
                if i in fine and i in coarse:
                    r = coarse[i]
                    situations.append((np.asarray(r['features'], dtype=float), fine[i]['right'], r['right'],
                                       r['both']))
                    used.append([seed, i])
        row = {'bench': 'dreflex_grid', 'family': family.name, 'model': os.path.basename(args.model),
               'grid': args.grid, 'coarse': args.coarse, 'both_grid': args.both_grid,
               'sets': [list(s) for s in args.sets], 'used': used,
               **compare(m, situations, fine_grid, coarse_grid, args.grid, args.coarse)}
    print(f"{row['situations']} situations with both grids in the store; {row['mismatches']} coarse outcomes "
          f"differ from the fine grid's")
    print(f"D-Reflex's avoidable (its 3 x 3 rule on the {args.grid} x {args.grid} grid): {row['dreflex_avoidable']};"
          f" the right-hand pick saves {row['right_coarse_pct']}% among the {args.coarse} x {args.coarse} grid, "
          f"{row['right_fine_pct']}% among the {args.grid} x {args.grid}; random {row['random_fine_pct']}%")
    print(f"avoidable by any coarse contact {row['issue_avoidable']}, of which {row['isolated']} without a saving "
          f"2 x 2 block of the {args.coarse} x {args.coarse} grid; {row['isolated_robust_on_fine']} of those robust "
          f"on the fine grid; fine neighbours of their saving contacts that save: {row['isolated_neighbours_pct']}%; "
          f"{row['avoidable_on_fine_only']} situations saved only by fine-grid contacts")
    print(json.dumps(row))


if __name__ == '__main__':
    main()
