"""What the reflex benches report: shares of the avoidable falls avoided, their spread and their uncertainty.

:func:`pct`, :func:`spread` and :func:`uncertainty` are shared by bench/policy.py, bench/policy_cv.py and
bench/policy_pool.py (which pools the held-out sets of the first); :func:`report` prints bench/policy.py's
table and :func:`publish` copies its small outputs, named by configuration.
"""

import argparse
import json
import os
import shutil
from typing import List, Optional, Sequence

import numpy as np

from mtmb_ros.reflex.model import ReflexModel
from .policy_json import CurveRow, PolicyJson, SeedSpread, Spread, Uncertainty


def pct(a: float, b: float) -> Optional[float]:
    """Return ``a`` in percent of ``b``, to 0.1 (None when ``b`` is 0)."""
    return round(100.0 * a / b, 1) if b else None


def spread(shares: Sequence[Optional[float]]) -> Spread:
    """Return per-seed ``shares`` (percent, None where nothing was avoidable) with their median, min and max."""
    known = [v for v in shares if v is not None]
    return {'seeds': len(shares), 'best_of': list(shares), 'median': float(np.median(known)) if known else None,
            'min': min(known) if known else None, 'max': max(known) if known else None}


def seed_spread(by_seed: Sequence[Sequence[bool]], n_av: int, seeded: Sequence[ReflexModel]) -> SeedSpread:
    """Return the full-size model's best-of share per classifier seed (seed 0 is the reported one), and its spread."""
    return {**spread([pct(sum(s), n_av) for s in by_seed]),
            'choices': [{h: f"{m.meta['hands'][h]['view']}/{m.meta['hands'][h]['estimator']}" for h in m.views}
                        | {'hand_rule': m.hand_rule} for m in seeded]}


def uncertainty(learned: Sequence[bool], frequent: Sequence[bool]) -> Uncertainty:
    """Return the 95% intervals of the learned (best of) and most frequent shares, and their paired test.

    Each list holds, per avoidable held-out situation, whether that contact saved it. The comparison is paired
    (the same situations): McNemar's exact test, a two-sided binomial test of the situations only one saves.
    """
    from scipy.stats import binomtest

    def ci(hits: Sequence[bool]) -> Optional[List[float]]:
        if not hits:
            return None
        lo, hi = binomtest(sum(hits), len(hits)).proportion_ci(method='wilson')
        return [round(100 * float(lo), 1), round(100 * float(hi), 1)]
    only_l = sum(a and not b for a, b in zip(learned, frequent))
    only_f = sum(b and not a for a, b in zip(learned, frequent))
    p = binomtest(only_l, only_l + only_f).pvalue if only_l + only_f else 1.0
    return {'best_of_ci95': ci(learned), 'frequent_ci95': ci(frequent), 'learned_only': only_l,
            'frequent_only': only_f, 'paired_p': round(float(p), 3)}


def report(row: PolicyJson) -> None:
    """Print bench/policy.py's table of ``row`` (its policy.json)."""
    def f(v: Optional[float]) -> str:
        return '-' if v is None else f'{v:.1f}'
    a = row['avoided_pct_of_avoidable']
    print(f"\n{row['test_situations']} held-out situations, {row['avoidable']} avoidable "
          f"({row['avoidable_right']} with the right hand); {row['train_situations']} training situations, "
          f"{row['train_episodes']} training episodes ({row['evals_per_task']} per task)")
    if row['grid_training']:
        g = row['grid_training']
        print(f"of which {g['situations']} situations on the grids (seed, count: {g['sets']}), {g['episodes']} episodes"
              f"; recipe {row['recipe']}")
    if row['grid_validation']:
        v = row['grid_validation']
        print(f"model chosen on {v['situations']} validation situations (seed, count: {v['sets']}), "
              f"{v['episodes']} grid episodes; {row['training_cost_episodes']} episodes in all")
    print(f"{'contact':34s} {'right %':>8s} {'both %':>8s} {'best of %':>9s}   (of the avoidable falls avoided)")
    print(f"{'learned reflex':34s} {f(a['right']):>8s} {f(a['both']):>8s} {f(a['best_of']):>9s}")
    rb, fb = row['random_pct_by_hands'], row['frequent_pct_by_hands']
    print(f"{'uniform random (grid expectation)':34s} {f(rb['right']):>8s} {f(rb['both']):>8s} "
          f"{f(row['random_pct']):>9s}")
    print(f"{'most often saving in training':34s} {f(fb['right']):>8s} {f(fb['both']):>8s} "
          f"{f(row['frequent_pct']):>9s}")
    print(f"{'oracle (best grid contact)':34s} {'':>8s} {'':>8s} {f(row['oracle_pct']):>9s}")
    d = row['dreflex']
    for name, x in (("a right-hand contact whose 3 x 3 grid neighbourhood saves", d),
                    (f"a saving {d['patch']['cells']} x {d['patch']['cells']} block, D-Reflex's 15 cm", d['patch'])):
        print(f"D-Reflex's avoidable ({name}): {x['avoidable']}; learned right hand {f(x['right_pct'])}, "
              f"best of {f(x['best_of_pct'])}; most frequent right {f(x['frequent_right_pct'])}")
    u = row['uncertainty']
    print(f"95% intervals: learned (best of) {u['best_of_ci95']}, most frequent {u['frequent_ci95']}; saved by one "
          f"only: learned {u['learned_only']}, most frequent {u['frequent_only']} (paired exact p {u['paired_p']})")

    def point(c: CurveRow) -> str:
        over = '' if c.get('budget_reached', True) else f", budget {c['budget']} not reached"
        return f"{c['train_situations']} situations ({c.get('train_episodes', '?')} episodes{over}): {f(c['best_of'])}"
    print('\nlearning curve (best of, % of the avoidable):  ' + ', '.join(point(c) for c in row['learning_curve']))
    sp = row['seed_spread']
    if sp['seeds'] > 1:
        print(f"over {sp['seeds']} classifier seeds (best of): {', '.join(f(v) for v in sp['best_of'])}; median "
              f"{f(sp['median'])}, range {f(sp['min'])}-{f(sp['max'])}")
    print(f"estimators: {row['estimators']}; views: {row['views']}; hand rule: {row['hand_rule']}; "
          f"{row['test_episodes']} held-out episodes; {row['minutes']} min")


def publish(args: argparse.Namespace, row: PolicyJson) -> None:
    """Copy the small outputs into ``args.publish``, named by training size, validation and held-out seeds."""
    os.makedirs(args.publish, exist_ok=True)
    n = row['train_situations']
    val = '-val' + '+'.join(str(s) for s, _ in args.validate) if args.validate else ''
    val = ('-grids' + '+'.join(str(s) for s, _ in args.train_grids) if args.train_grids else '') + val
    if args.ensemble > 1 or any(args.smooth):
        val += f"-ens{args.ensemble}-smooth{'+'.join(f'{v:g}' for v in args.smooth)}"
    val += f'-{args.hand_rule}first' if args.hand_rule else ''
    with open(os.path.join(args.publish, f"policy-train{n}{val}-test{row['test_seed']}.json"), 'w') as f:
        json.dump(row, f, indent=1)
    if args.save_model and os.path.exists(args.save_model + '.json'):
        shutil.copy(args.save_model + '.json', os.path.join(args.publish, f'model-train{n}{val}.json'))
    train = os.path.join(args.out, 'train')
    for name in sorted(os.listdir(train)) if os.path.isdir(train) else ():
        src = os.path.join(train, name, 'summary.json')
        if os.path.exists(src):
            shutil.copy(src, os.path.join(args.publish, f'train-{name}.summary.json'))
    print(f'published to {args.publish}')
