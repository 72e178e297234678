"""The reflex's training recipes compared leaving one dense-grid seed out (``bench/policy_cv.py``).

For each grid seed in turn, every recipe is trained on the archives and the other seeds' grids and picks, on
each of the held-out seed's situations, its right-hand and both-hands grid contacts; the grid says whether they
save. :class:`CrossValidation` counts the saves, per recipe and learning-curve share; :meth:`CrossValidation.row`
is the bench's JSON row and :func:`print_table` its table.
"""

import argparse
from typing import Dict, List, Optional, Sequence, Tuple, TypedDict

import numpy as np

from mtmb_ros.reflex import candidates as cand
from mtmb_ros.reflex import data, model, training
from mtmb_ros.reflex.data import GridRecord, outcomes, TrainingSet
from .evaluation import Family
from .policy_report import pct

#: What is counted: right-hand, both-hands and offered (best of) saves, and the right-hand and offered saves among
#: D-Reflex's avoidable situations (``dreflex_*``: cand.robust_cells, its test set's rule) and among those with
#: a saving block of its physical size (``patch_*``).
KINDS = ('right', 'both', 'best_of', 'dreflex_right', 'dreflex_best_of', 'patch_right', 'patch_best_of')
Recipe = Tuple[str, int, Dict[str, float]]


class HandPick(TypedDict):
    """One hand set's pick on a held-out situation: its probability (to 1e-4) and whether it saves."""

    probability: float
    saved: bool


class CvPick(TypedDict):
    """A full-size recipe's picks on one avoidable held-out situation (for judging hand rules after the run)."""

    seed: int
    situation: int
    dreflex_avoidable: bool
    patch_avoidable: bool
    right: HandPick
    both: HandPick


class Fold(TypedDict):
    """A held-out seed: its avoidable situations and what each full-size recipe saves of them (by :data:`KINDS`)."""

    avoidable: int
    dreflex_avoidable: int
    patch_avoidable: int
    saved: Dict[str, Dict[str, int]]


class RecipeRow(TypedDict):
    """A recipe's saves at full size, in counts and in percent of their avoidable situations, and its picks."""

    recipe: str
    ensemble: int
    smoothing: Dict[str, float]
    saved: Dict[str, int]
    pct_of_avoidable: Dict[str, Optional[float]]
    picks: List[CvPick]


class CurveShare(TypedDict):
    """A learning-curve share: the training grid situations of each fold, and each recipe's best-of percent."""

    share: float
    grid_situations_per_fold: List[int]
    best_of_pct: Dict[str, Optional[float]]


class PolicyCvJson(TypedDict):
    """``policy_cv.json``: bench/policy_cv.py's row."""

    bench: str
    family: str
    train_situations: int
    grids: List[List[int]]
    view: str
    estimator: str
    avoidable: int
    dreflex_avoidable: int
    patch_avoidable: int
    patch_cells: int
    recipes: List[RecipeRow]
    curve: List[CurveShare]
    frequent_grid_pct: Dict[str, Optional[float]]
    per_seed: Dict[str, Fold]
    minutes: float


def recipes(args: argparse.Namespace) -> List[Recipe]:
    """Return the recipes compared: (name, ensemble, smoothing)."""
    smooth = dict(zip(data.HANDS, args.smooth))
    off = {h: 0.0 for h in data.HANDS}
    return [('one seed', 1, off), (f'{args.ensemble} seeds', args.ensemble, off), ('one seed, smoothed', 1, smooth),
            (f'{args.ensemble} seeds, smoothed', args.ensemble, smooth)]


def frequent_grid_contacts(recs: Sequence[GridRecord]) -> Tuple[Dict[str, int], str]:
    """Return {hands: grid index} of the contact saving the most of ``recs``, and the hand set saving more."""
    best = {h: int(np.argmax(np.sum([outcomes(r, h) for r in recs], axis=0))) for h in data.HANDS}
    saves = {h: sum(outcomes(r, h)[best[h]] for r in recs) for h in data.HANDS}
    return best, max(data.HANDS, key=lambda h: (saves[h], h == 'right'))


class CrossValidation:
    """The saves of every recipe and learning-curve share, each grid seed held out in turn (:meth:`hold_out`)."""

    def __init__(self, args: argparse.Namespace, family: Family, grids: Dict[str, np.ndarray],
                 archives: List[TrainingSet], sets: Dict[int, List[GridRecord]]) -> None:
        self.args, self.family, self.grids, self.archives, self.sets = args, family, grids, archives, sets
        self.dense = {seed: data.from_grid_records(recs, grids, family.feature_names(), family.name)
                      for seed, recs in sets.items()}
        self.recipes = recipes(args)
        self.shares = [k / args.curve for k in range(1, args.curve + 1)]
        self.counts = {(f, name): {k: 0 for k in KINDS} for f in self.shares for name, _, _ in self.recipes}
        self.used: Dict[float, List[int]] = {f: [] for f in self.shares}  # training grid situations per fold
        self.frequent = {k: 0 for k in KINDS}   # the grid contact saving most
        self.avoidable = self.robust = self.patched = 0
        self.cells = cand.dreflex_patch_cells(family.cfg.scenario, args.grid)  # D-Reflex's 15 cm in grid cells
        # The full-size recipes' saves on each held-out seed: folds a later check can read alone.
        self.per_seed: Dict[int, Fold] = {}
        # Per held-out situation: each hand set's P and outcome.
        self.picks: Dict[str, List[CvPick]] = {name: [] for name, _, _ in self.recipes}

    def hold_out(self, held: int) -> None:
        """Train on every seed but ``held``, and count what each recipe saves on ``held``'s avoidable situations."""
        args = self.args
        others = data.merge([d for s, d in self.dense.items() if s != held])
        # One fixed order of the other seeds' situations: the curve's subsets are nested and mix the seeds.
        order = np.random.default_rng(0).permutation(others.situations())
        av = [r for r in self.sets[held] if any(r['right']) or any(r['both'])]
        self.avoidable += len(av)
        robust_av = [cand.robustly_avoidable(r['right'], args.grid) for r in av]    # D-Reflex's rule, once
        self.robust += sum(robust_av)
        patch_av = [cand.patch_avoidable(r['right'], args.grid, self.cells) for r in av]
        self.patched += sum(patch_av)
        flagged = list(zip(av, robust_av, patch_av))
        self._count_frequent(held, flagged)
        self.per_seed[held] = {'avoidable': len(av), 'dreflex_avoidable': sum(robust_av),
                               'patch_avoidable': sum(patch_av), 'saved': {}}
        for f in self.shares:
            n = max(1, round(len(order) * f))
            self.used[f].append(n)
            ts = data.merge(self.archives + [others.subset(order[:n])])
            for name, k, smooth in self.recipes:
                m = training.train(ts, self.grids, estimator=args.estimator, view=args.view, ensemble=k,
                                   smoothing=smooth, solutions=False)
                before = dict(self.counts[f, name])
                self._count_picks(held, f, name, m, flagged)
                if f == 1.0:
                    self.per_seed[held]['saved'][name] = {w: self.counts[f, name][w] - before[w] for w in before}
        print(f'seed {held} held out: {len(av)} avoidable; ' + ', '.join(
            f"{n} {self.counts[1.0, n]['best_of']}" for n, _, _ in self.recipes) + ' (best of, running totals)',
            flush=True)

    def _count_frequent(self, held: int, flagged: Sequence[Tuple[GridRecord, bool, bool]]) -> None:
        """Count the saves of the other seeds' most saving grid contact."""
        best, hands = frequent_grid_contacts([r for s, recs in self.sets.items() if s != held for r in recs])
        for r, rob, pat in flagged:
            for which, h in (('right', 'right'), ('both', 'both'), ('best_of', hands)):
                hit = bool(outcomes(r, h)[best[h]])
                self.frequent[which] += hit
                if which != 'both':
                    self.frequent[f'dreflex_{which}'] += rob and hit
                    self.frequent[f'patch_{which}'] += pat and hit

    def _count_picks(self, held: int, f: float, name: str, m: model.ReflexModel,
                     flagged: Sequence[Tuple[GridRecord, bool, bool]]) -> None:
        """Count the saves of the picks of model ``m`` (recipe ``name``, curve share ``f``)."""
        counts = self.counts[f, name]
        for r, rob, pat in flagged:
            sel = m.select(r['features'])
            hand_picks: Dict[str, HandPick] = {}
            for which, c in (('right', sel.right), ('both', sel.both), ('best_of', sel.best)):
                at = np.abs(self.grids[c.hands] - np.asarray(c.command)).max(axis=1) < 1e-9
                ok = bool(outcomes(r, c.hands)[int(np.flatnonzero(at)[0])])
                counts[which] += ok
                counts['dreflex_right'] += ok and rob and which == 'right'
                counts['dreflex_best_of'] += ok and rob and which == 'best_of'
                counts['patch_right'] += ok and pat and which == 'right'
                counts['patch_best_of'] += ok and pat and which == 'best_of'
                if which != 'best_of':
                    hand_picks[which] = {'probability': round(float(c.probability), 4), 'saved': ok}
            if f == 1.0:
                self.picks[name].append({'seed': held, 'situation': r['situation'], 'dreflex_avoidable': rob,
                                         'patch_avoidable': pat, 'right': hand_picks['right'],
                                         'both': hand_picks['both']})

    def row(self, minutes: float) -> PolicyCvJson:
        """Return the bench's JSON row."""
        args, avoidable, robust, patched = self.args, self.avoidable, self.robust, self.patched
        curve: List[CurveShare] = [{'share': f, 'grid_situations_per_fold': self.used[f], 'best_of_pct': {
            name: pct(self.counts[f, name]['best_of'], avoidable) for name, _, _ in self.recipes}}
            for f in self.shares]
        of = {'right': avoidable, 'both': avoidable, 'best_of': avoidable, 'dreflex_right': robust,
              'dreflex_best_of': robust, 'patch_right': patched, 'patch_best_of': patched}
        return {'bench': 'policy_cv', 'family': self.family.name, 'train_situations': args.train_situations,
                'grids': [list(g) for g in args.grids], 'view': args.view, 'estimator': args.estimator,
                'avoidable': avoidable, 'dreflex_avoidable': robust, 'patch_avoidable': patched,
                'patch_cells': self.cells,
                'recipes': [
                    {'recipe': name, 'ensemble': k, 'smoothing': smooth, 'saved': self.counts[1.0, name],
                     'pct_of_avoidable': {w: pct(v, of[w]) for w, v in self.counts[1.0, name].items()},
                     'picks': self.picks[name]} for name, k, smooth in self.recipes], 'curve': curve,
                'frequent_grid_pct': {w: pct(self.frequent[w], of[w]) for w in KINDS},
                'per_seed': {str(s): v for s, v in self.per_seed.items()}, 'minutes': minutes}


def print_table(row: PolicyCvJson, seeds: int) -> None:
    """Print the recipes' shares of the avoidable situations over ``seeds`` held-out grid seeds, and the curve."""
    print(f"\n{row['avoidable']} avoidable situations over {seeds} grid seeds, each held out once; "
          f"{row['view']} / {row['estimator']}")
    print(f"{'recipe':28s} {'right %':>8s} {'both %':>8s} {'best of %':>9s}   right %, best of % of D-Reflex's "
          f"{row['dreflex_avoidable']} avoidable (3 x 3 window) and {row['patch_avoidable']} "
          f"({row['patch_cells']} x {row['patch_cells']} block: its 15 cm)")
    shown = [(r['recipe'], r['pct_of_avoidable']) for r in row['recipes']]
    for name, p in shown + [('the grid contact saving most', row['frequent_grid_pct'])]:
        print(f"{name:28s} {p['right']:8.1f} {p['both']:8.1f} {p['best_of']:9.1f}   "
              f"{p['dreflex_right']}, {p['dreflex_best_of']}; {p['patch_right']}, {p['patch_best_of']}")
    if len(row['curve']) > 1:
        print('learning curve (best of %; training grid situations per fold):')
        for c in row['curve']:
            print(f"  {c['share']:.2f} ({'/'.join(map(str, c['grid_situations_per_fold']))}): " + ', '.join(
                f'{n} {v}' for n, v in c['best_of_pct'].items()))
