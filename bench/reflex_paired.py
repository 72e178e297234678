#!/usr/bin/env python3
"""Two reflex learning curves compared situation by situation at equal budgets (McNemar's exact test).

    .venv/bin/python bench/reflex_paired.py results/published/reflex/curves-archives.json \
        results/published/reflex/curves-grids.json

Reads two ``curves-<kind>.json`` of bench/reflex_curves.py (made on the same held-out situations) and the
held-out grids from the outcome store, and compares, at every budget both curves have, each classifier seed's
picks of the first curve with the same seed's of the second (:func:`mtmb_ros.studies.reflex.heldout.paired`): per
measure, the avoidable situations only the first saves, only the second, and the exact two-sided p of those
discordant pairs. Nothing is trained or simulated. Prints a table and one JSON line
``{"bench": "reflex_paired", ...}`` (also written to ``--out``).
"""

import argparse
import json

from mtmb_ros.studies.reflex import evaluation, heldout


def parse(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    p.add_argument('a', help='a curves-<kind>.json')
    p.add_argument('b', help='another, on the same held-out situations')
    p.add_argument('--store', default='results/published/reflex/store', metavar='DIR')
    p.add_argument('--config', default='config/reflex.yaml', metavar='YAML',
                   help="the configuration the held-out grids were simulated with (their folders' key)")
    p.add_argument('--out', help='also write the JSON line to this file')
    return p.parse_args(argv)


def compare(a, b, held):
    """Return, per budget both curves have, each seed's :func:`heldout.paired` of a's picks against b's."""
    by_budget = {p['budget']: p for p in b['points']}
    out = []
    for p in a['points']:
        q = by_budget.get(p['budget'])
        if q is None:
            continue
        seeds = [{'seed': s['seed'], 'measures': heldout.paired(held, heldout.decode(s['picks']),
                                                                heldout.decode(t['picks']))}
                 for s, t in zip(p['seeds'], q['seeds'])]
        out.append({'budget': p['budget'], 'episodes': [p['train_episodes'], q['train_episodes']], 'seeds': seeds})
    return out


def main(argv=None):
    args = parse(argv)
    with open(args.a) as f:
        a = json.load(f)
    with open(args.b) as f:
        b = json.load(f)
    if a['heldout_order'] != b['heldout_order'] or a['key'] != b['key']:
        raise SystemExit('the two curves are not on the same held-out situations')
    family = evaluation.Family(a['family'], args.config)
    if family.key() != a['key']:
        raise SystemExit(f"--config gives key {family.key()}, the curves' held-out grids ran under {a['key']}")
    try:
        held = heldout.from_store(args.store, a['key'], a['heldout_order'], family.cfg.scenario)
    except ValueError as e:
        raise SystemExit(str(e))
    rows = compare(a, b, held)
    print(f"{a['kind']} (a) against {b['kind']} (b): avoidable situations only a's pick saves / only b's, p")
    for r in rows:
        cells = []
        for m in heldout.MEASURES:
            cells.append(f"{m} " + ' '.join(f"{s['measures'][m]['a_only']}/{s['measures'][m]['b_only']} "
                                            f"(p {s['measures'][m]['p']:.2g})" for s in r['seeds']))
        print(f"  budget {r['budget']:6d} ({r['episodes'][0]} / {r['episodes'][1]} episodes): " + '; '.join(cells))
    line = json.dumps({'bench': 'reflex_paired', 'a': a['kind'], 'b': b['kind'], 'key': a['key'], 'budgets': rows})
    print(line)
    if args.out:
        with open(args.out, 'w') as f:
            f.write(line + '\n')


if __name__ == '__main__':
    main()
