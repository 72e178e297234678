"""The run of ``bench/policy.py``: train the reflex, let it pick on the held-out grids, and measure what it saves.

:func:`simulate` gathers the training data (MTMB-MAP-Elites runs, results folders, dense grids), the held-out
and validation grids, trains the models of the learning curve and the other classifier seeds, and simulates
every contact they pick off the grids. :func:`measure` turns that into the bench's JSON row.
"""

import argparse
from dataclasses import dataclass
from multiprocessing.pool import Pool
import os
from typing import Dict, List, Optional, Sequence, Tuple

import numpy as np

from mtmb_ros.reflex import candidates as cand
from mtmb_ros.reflex import data, training
from mtmb_ros.reflex.data import GridRecord, TrainingSet
from mtmb_ros.reflex.grid_validation import GridValidation
from mtmb_ros.reflex.model import ReflexModel, Selection
from . import curves, evaluation
from .bench_data import grid_records, training_set
from .curves import TrainingPoint
from .evaluation import Family
from .policy_json import Baselines, Costs, CurveRow, DreflexShares, PerSituation, PolicyJson, PolicyShares, Shares
from .policy_report import pct, seed_spread, uncertainty

#: A hand set's most frequent training contact and the training situations it saved (``data.most_frequent``).
Frequent = Optional[Tuple[Tuple[float, ...], int]]


@dataclass
class PolicyRun:
    """What :func:`simulate` gives: the training data, the models and the held-out outcomes."""

    family: Family
    ts: TrainingSet
    train_episodes: int
    recs: List[GridRecord]              # the held-out situations' grid records
    dense: List[GridRecord]             # the grid records of the dense training sets
    gv: Optional[GridValidation]
    groups: List[int]                   # the training situations, in curve order
    points: List[TrainingPoint]         # the learning curve's points
    below: List[int]                    # budgets under the first training situation's episodes
    sizes: List[int]                    # the training sizes the models were trained on (the full one last)
    estimator: Optional[str]
    models: Dict[int, ReflexModel]
    seeded: List[ReflexModel]           # the full-size model, then its other classifier seeds
    outcomes: evaluation.Outcomes
    picks: Dict[int, List[Selection]]
    seed_picks: List[List[Selection]]
    frequent: Dict[str, Frequent]

    def full(self) -> ReflexModel:
        """Return the model trained on every training situation (the headline figures and the saved model)."""
        return self.models[self.sizes[-1]]


def grids_of(args: argparse.Namespace, family: Family) -> Dict[str, np.ndarray]:
    """Return the held-out grids (right hand ``--grid`` squared, both hands ``--both-grid`` to the fourth)."""
    sc = family.cfg.scenario
    return {'right': cand.grid('right', sc, args.grid), 'both': cand.grid('both', sc, args.both_grid)}


def with_dense(args: argparse.Namespace, family: Family, pool: Pool, grids: Dict[str, np.ndarray],
               ts: Optional[TrainingSet], train_episodes: int) -> Tuple[TrainingSet, int, List[GridRecord]]:
    """Add the dense training grids' rows: return the training set, its simulated episodes and those grids."""
    dense = [r for seed, n in args.train_grids for r in grid_records(args, family, pool, seed, n, 'grid training')]
    if dense:       # every grid contact of these situations is a row, and its episode a training cost
        ds = data.from_grid_records(dense, grids, family.feature_names(), family.name)
        ts = ds if ts is None else data.merge([ts, ds])
        train_episodes += len(ds)
    if ts is None:
        raise ValueError('no training data: give --train-situations, --train-folders or --train-grids')
    return ts, train_episodes, dense


Models = Tuple[Dict[int, ReflexModel], List[ReflexModel]]


def train_models(args: argparse.Namespace, ts: TrainingSet, grids: Dict[str, np.ndarray],
                 gv: Optional[GridValidation], sizes: Sequence[int]) -> Models:
    """Train a model per training size, and the full size's other classifier seeds (chosen the same way)."""
    groups = ts.situations()
    how = {'estimator': None if args.estimator == 'auto' else args.estimator, 'view': args.view,
           'grid_validation': gv, 'ensemble': args.ensemble, 'smoothing': dict(zip(data.HANDS, args.smooth)),
           'solutions': args.candidates == 'grid+solutions', 'hand_rule': args.hand_rule}
    models = {}
    for n in sizes:
        models[n] = training.train(ts.subset(groups[:n]), grids, extra_meta={'train_situations': n}, **how)
        print(f"model on {n} training situations: " + ', '.join(
            f"{h} {m['view']}/{m['estimator']}" for h, m in models[n].meta['hands'].items()), flush=True)
    # Other classifier seeds of the full-size model, each chosen the same way (the figure's spread over them).
    seeded = [models[sizes[-1]]] + [training.train(ts, grids, seed=s, extra_meta={'train_situations': sizes[-1]},
                                                   **how) for s in range(1, args.seeds)]
    return models, seeded


def simulate(args: argparse.Namespace, family: Family, pool: Pool) -> PolicyRun:
    """Gather the data, train the models and simulate every contact they pick off the held-out grids."""
    grids = grids_of(args, family)
    ts, train_episodes = training_set(args, family, pool) if args.train_situations or args.train_folders else (
        None, 0)
    recs = grid_records(args, family, pool)
    ts, train_episodes, dense = with_dense(args, family, pool, grids, ts, train_episodes)
    val = [r for seed, n in args.validate for r in grid_records(args, family, pool, seed, n, 'validation')]
    gv = GridValidation.from_records(val, grids) if val else None
    groups = ts.situations()
    points, below = curves.curve_points(ts, groups, args.curve, args.curve_episodes)
    for b in below:
        print(f'no learning-curve point at {b} episodes: the first training situation has more', flush=True)
    # The full-size model is always trained: it gives the headline figures and the saved model.
    sizes = sorted({p['train_situations'] for p in points} | {len(groups)})
    models, seeded = train_models(args, ts, grids, gv, sizes)
    outcomes = evaluation.Outcomes(os.path.join(os.path.abspath(args.out), 'test', f'c{family.key()}',
                                                f'extra-s{args.test_seed}.jsonl'), grids, family, recs)
    picks = {n: [m.select(r['features']) for r in recs] for n, m in models.items()}
    seed_picks = [picks[sizes[-1]]] + [[m.select(r['features']) for r in recs] for m in seeded[1:]]
    frequent = {h: data.most_frequent(ts, h, family.cfg.scenario.cell_size) for h in data.HANDS}
    for i in range(len(recs)):
        for sels in list(picks.values()) + seed_picks[1:]:
            outcomes.want(i, 'right', sels[i].right.command)
            outcomes.want(i, 'both', sels[i].both.command)
        for h, fr in frequent.items():
            if fr is not None:
                outcomes.want(i, h, fr[0])
    outcomes.run(pool)
    return PolicyRun(family, ts, train_episodes, recs, dense, gv, groups, points, below, sizes,
                     None if args.estimator == 'auto' else args.estimator, models, seeded, outcomes, picks,
                     seed_picks, frequent)


def _choice(sel: Selection, which: str) -> Tuple[str, Tuple[float, ...]]:
    c = sel.best if which == 'best_of' else getattr(sel, which)
    return c.hands, c.command


class Saved:
    """Which avoidable held-out situations (a grid contact saves them) a policy's selections save."""

    def __init__(self, run: PolicyRun) -> None:
        self.run = run
        self.avoidable = [i for i, r in enumerate(run.recs) if any(r['right']) or any(r['both'])]

    def by(self, sels: Sequence[Selection], which: str) -> List[bool]:
        """Whether the policy whose selections are ``sels`` saves each avoidable held-out situation."""
        return [self.run.outcomes.saves(i, *_choice(sels[i], which)) for i in self.avoidable]

    def by_contact(self, hands: str, fr: Frequent) -> List[bool]:
        """Whether one fixed contact (a most frequent one; None: no contact) saves each avoidable situation."""
        if fr is None:
            return [False] * len(self.avoidable)
        return [self.run.outcomes.saves(i, hands, fr[0]) for i in self.avoidable]

    def policy_row(self, args: argparse.Namespace, n: int) -> PolicyShares:
        """Return the shares the model trained on ``n`` situations saves (a curve point, or the full figures)."""
        run, dense_seeds = self.run, {seed for seed, _ in args.train_grids}

        def share(which: str) -> Optional[float]:
            return pct(sum(self.by(run.picks[n], which)), len(self.avoidable))
        return {'train_situations': n, 'train_rows': int(run.models[n].meta['rows']),
                'grid_situations': sum(run.ts.groups[g][0] in dense_seeds for g in run.groups[:n]),
                'right': share('right'), 'both': share('both'), 'best_of': share('best_of')}


def dreflex_shares(args: argparse.Namespace, saved: Saved,
                   learned: Sequence[bool]) -> Tuple[DreflexShares, List[int], List[int], List[bool]]:
    """Return the shares over D-Reflex's avoidable situations: its 3 x 3 neighbourhood rule, and its size's block.

    Returns them, the two sets (indices into the avoidable situations) and which of the avoidable situations the
    full-size model's right-hand contact saves.
    """
    run, avoidable = saved.run, saved.avoidable
    # D-Reflex's test set: the situations with a right-hand contact whose 3 x 3 neighbourhood saves, right hand only.
    robust = [k for k, i in enumerate(avoidable) if cand.robustly_avoidable(run.recs[i]['right'], args.grid)]
    # And those with a saving block of D-Reflex's physical size (its 3 x 3 window spans 15 cm of its finer grid).
    cells = cand.dreflex_patch_cells(run.family.cfg.scenario, args.grid)
    patch = [k for k, i in enumerate(avoidable) if cand.patch_avoidable(run.recs[i]['right'], args.grid, cells)]
    right_saved = saved.by(run.picks[run.sizes[-1]], 'right')
    frequent_right = saved.by_contact('right', run.frequent['right'])

    def shares(ks: Sequence[int]) -> Shares:
        return {'avoidable': len(ks), 'right_pct': pct(sum(right_saved[k] for k in ks), len(ks)),
                'best_of_pct': pct(sum(learned[k] for k in ks), len(ks)),
                'frequent_right_pct': pct(sum(frequent_right[k] for k in ks), len(ks))}
    return {**shares(robust), 'patch': {'cells': cells, **shares(patch)}}, robust, patch, right_saved


def baselines(saved: Saved) -> Baselines:
    """Return the uniform random contact's shares (exact expectations over the grids) and the frequent ones'."""
    run, avoidable, n_av = saved.run, saved.avoidable, len(saved.avoidable)
    random_right = np.mean([np.mean(run.recs[i]['right']) for i in avoidable]) if n_av else 0.0
    random_both = np.mean([np.mean(run.recs[i]['both']) for i in avoidable]) if n_av else 0.0
    random_all = (random_right + random_both) / 2     # a hand set at random, then a contact of its grid
    freq = {h: (pct(sum(saved.by_contact(h, fr)), n_av) if fr else None) for h, fr in run.frequent.items()}
    # The one most frequent contact overall: that of the hand set whose contact saved more training situations.

    def rank(h: str) -> Tuple[int, bool]:
        fr = run.frequent[h]
        return (fr[1] if fr is not None else -1, h == 'right')
    f_hand = max(data.HANDS, key=rank)
    return {'random_pct': pct(random_all, 1.0), 'random_pct_by_hands': {'right': pct(random_right, 1.0),
                                                                        'both': pct(random_both, 1.0)},
            'frequent_pct': freq[f_hand], 'frequent_hands': f_hand, 'frequent_pct_by_hands': freq,
            'frequent_contact': {h: (list(fr[0]) if fr else None) for h, fr in run.frequent.items()}}


def _recipe(args: argparse.Namespace, run: PolicyRun) -> Costs:
    """Return the training's recipe and cost: the grid training sets, the recipe, the validation grids."""
    gv, dense = run.gv, run.dense
    return {'grid_training': {'sets': [list(v) for v in args.train_grids], 'situations': len(dense),
                              'episodes': sum(len(r['right']) + len(r['both']) for r in dense)} if dense else None,
            'recipe': {'view': args.view, 'estimator': run.estimator, 'ensemble': args.ensemble,
                       'smoothing': dict(zip(data.HANDS, args.smooth)), 'candidates': args.candidates,
                       'hand_rule': args.hand_rule},
            'grid_validation': {'sets': [list(v) for v in args.validate], 'situations': len(gv),
                                'episodes': gv.episodes} if gv is not None else None,
            'training_cost_episodes': int(run.train_episodes) + (gv.episodes if gv is not None else 0)}


def measure(args: argparse.Namespace, run: PolicyRun, minutes: float) -> PolicyJson:
    """Return the bench's row: what the policy saves against the baselines, the curve, the spread, the recipe."""
    saved = Saved(run)
    avoidable, n_av, recs, full_model = saved.avoidable, len(saved.avoidable), run.recs, run.full()
    curve: List[CurveRow] = [{**saved.policy_row(args, p['train_situations']), **p} for p in run.points]
    full = saved.policy_row(args, run.sizes[-1])
    base = baselines(saved)
    test_episodes = sum(len(r['right']) + len(r['both']) for r in recs) + len(run.outcomes.known)
    by_seed = [saved.by(sels, 'best_of') for sels in run.seed_picks]      # seed 0 first: the reported model
    learned = by_seed[0]
    frequented = saved.by_contact(base['frequent_hands'], run.frequent[base['frequent_hands']])
    dreflex, robust, patch, right_saved = dreflex_shares(args, saved, learned)
    # Per avoidable situation, so that held-out sets can be pooled (and their paired test recomputed).
    per_situation: List[PerSituation] = [
        {'situation': i, 'learned': bool(a), 'frequent': bool(b), 'right': bool(right_saved[k]), 'dreflex': k in robust,
         'patch': k in patch, 'learned_by_seed': [bool(s[k]) for s in by_seed]}
        for k, (i, a, b) in enumerate(zip(avoidable, learned, frequented))]
    hands = full_model.meta['hands']
    return {'bench': 'policy', 'family': run.family.name, 'train_situations': len(run.groups),
            'train_episodes': int(run.train_episodes), 'evals_per_task': args.evals_per_task, **_recipe(args, run),
            'test_situations': len(recs), 'test_seed': args.test_seed, 'grid': args.grid, 'both_grid': args.both_grid,
            'avoidable': n_av, 'avoidable_right': sum(any(recs[i]['right']) for i in avoidable),
            'avoided_pct_of_avoidable': {k: full[k] for k in ('right', 'both', 'best_of')}, **base,
            'oracle_pct': 100.0 if n_av else None, 'dreflex': dreflex, 'learning_curve': curve,
            'learning_curve_by': {'budgets': args.curve_episodes, 'budgets_below_one_situation': run.below,
                                  'shares': None if args.curve_episodes else args.curve, 'counts': curves.COUNTS},
            'uncertainty': uncertainty(learned, frequented), 'per_situation': per_situation,
            'seed_spread': seed_spread(by_seed, n_av, run.seeded),
            'estimators': {h: m['estimator'] for h, m in hands.items()},
            'views': {h: m['view'] for h, m in hands.items()},
            'selected_by': {h: m['selected_by'] for h, m in hands.items()},
            'hand_rule': full_model.hand_rule, 'hand_rules': {n: m.hand_rule for n, m in run.models.items()},
            'validation': {h: m['validation'] for h, m in hands.items()},
            'test_episodes': int(test_episodes), 'minutes': minutes}
