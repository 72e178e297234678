#!/usr/bin/env python3
"""Pool held-out sets of the learned reflex: the share of all their avoidable falls avoided, with its test.

    .venv/bin/python bench/policy_pool.py results/published/policy/policy-train100-val1000+1001-test100[23].json

Each file is a ``policy.json`` of bench/policy.py (with ``per_situation``: what saved each avoidable situation).
The files must be of one model configuration on different held-out seeds. It prints, per file and pooled, the
learned (best of) and most frequent contact shares with 95% Wilson intervals, and McNemar's exact paired test
over the pooled situations; the random contact's pooled share is the average of the sets' weighted by their
avoidable situations. Then one JSON line ``{"bench": "policy_pool", ...}``.
"""

import argparse
import json
import os
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)

from policy import pct, uncertainty  # noqa: E402

SAME = ('train_situations', 'train_episodes', 'grid', 'both_grid', 'grid_validation')


def pool(rows):
    """Return the pooled comparison of ``policy.json`` rows; raise ValueError if they cannot be pooled."""
    if not rows:
        raise ValueError('nothing to pool')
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
    learned = [p['learned'] for r in rows for p in r['per_situation']]
    frequent = [p['frequent'] for r in rows for p in r['per_situation']]
    n = len(learned)
    random = sum(r['random_pct'] * r['avoidable'] for r in rows) / n if n else None
    return {'bench': 'policy_pool', 'test_seeds': seeds, 'test_situations': sum(r['test_situations'] for r in rows),
            'avoidable': n, 'learned_pct': pct(sum(learned), n), 'frequent_pct': pct(sum(frequent), n),
            'random_pct': round(random, 1) if random is not None else None, **uncertainty(learned, frequent)}


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    p.add_argument('files', nargs='+', help='policy.json files of bench/policy.py')
    args = p.parse_args(argv)
    rows = []
    for f in args.files:
        with open(f) as fh:
            rows.append(json.load(fh))
    try:
        out = pool(rows)
    except ValueError as e:
        p.error(str(e))
    for f, r in zip(args.files, rows):
        u = r['uncertainty']
        print(f"seed {r['test_seed']}: {r['avoidable']} avoidable; learned {r['avoided_pct_of_avoidable']['best_of']} "
              f"{u['best_of_ci95']}, most frequent {r['frequent_pct']} {u['frequent_ci95']}, random "
              f"{r['random_pct']}; saved by one only {u['learned_only']} / {u['frequent_only']} "
              f"({os.path.basename(f)})")
    print(f"pooled: {out['avoidable']} avoidable of {out['test_situations']}; learned {out['learned_pct']} "
          f"{out['best_of_ci95']}, most frequent {out['frequent_pct']} {out['frequent_ci95']}, random "
          f"{out['random_pct']}; saved by one only {out['learned_only']} / {out['frequent_only']}, paired exact p "
          f"{out['paired_p']}")
    print(json.dumps(out))


if __name__ == '__main__':
    main()
