#!/usr/bin/env python3
"""Learned reflex: how many avoidable falls of unseen situations the policy's contact avoids.

    nice -n 19 .venv/bin/python bench/policy.py --out results/policy --jobs 2 \
        --save-model results/policy/reflex.joblib                       # the full run (hours of CPU)
    .venv/bin/python bench/policy.py --analytic --out /tmp/policy-analytic          # tooling check, seconds

1. Training data: MTMB-MAP-Elites in-process on ``--train-situations`` Talos situations (both hand sets,
   ``--evals-per-task`` evaluations per task), in experiments of ``--chunk`` situations each (chunk ``c`` uses
   situation seed ``--train-seed + c``), run ``--jobs`` at a time; and/or the results folders ``--train-folders``
   (``mtmb experiment`` or bench/reproduce.py). Every evaluation is a row (mtmb_ros/reflex/data.py).
2. Held-out situations: ``--test-situations`` of ``--test-seed`` (never a training seed). On each, every contact
   of a ``--grid`` x ``--grid`` right-hand grid and a ``--both-grid``^4 both-hands grid (bench/fidelity.py's) is
   simulated; the situation is *avoidable* when one of them saves it (reaches f_max with the task's hands on the
   wall). That also gives the oracle (100% of the avoidable) and the uniform random contact (the share of
   saving grid contacts, its exact expectation over the grid; for ``best_of``, a hand set at random first).
3. The model (mtmb_ros/reflex/model.py) is trained on nested subsets of the training situations (``--curve``
   sizes, or the longest within each ``--curve-episodes`` budget of simulated training episodes: the learning
   curve, mtmb_ros/studies/reflex/curves.py) and on all of them, and picks, per held-out situation, the best right-hand
   and both-hands contact. Its estimator and view are chosen on ``--validate SEED:N`` situations, simulated on
   the same grids as the held-out ones (mtmb_ros/reflex/grid_validation.py; their episodes count as training
   cost), and it picks among the grids; without ``--validate``, by grouped cross-validation on the training rows,
   and among the grids and the training solutions (contacts off the grid are simulated). ``best_of`` is the
   contact the policy offers: its hand rule's (the more probable of the two, or one hand set always:
   ``--hand-rule``, or chosen on the validation grids; without either the more probable). The frequent baseline
   is the contact (20 cm bins) that saved the most training situations, simulated on every held-out one.
   ``dreflex`` is the right hand's (and the offered contact's) share of the situations avoidable by D-Reflex's
   rule (a contact whose 3 x 3 grid neighbourhood all saves), its 75%'s base; ``dreflex.patch`` the same over the
   situations with a saving block of D-Reflex's physical size (its 3 x 3 window spans 15 cm of its 21 x 21 grid:
   2 x 2 cells of an 11 x 11).

Everything is kept under ``--out`` (training experiments resume from their logs, grid outcomes are cached per
situation; names carry a hash of the physics and task configuration, so another ``--config`` / ``--set`` never
mixes with them), so running it again resumes. It prints a table and one JSON line, and writes ``policy.json`` (and,
with ``--publish DIR``, copies it, the model's metadata and the training summaries there). ``--save-model``
writes the model trained on all training situations (the file ``reflex_node`` loads).
"""

import json
import os
import time

import numpy as np
import yaml

from mtmb_ros.reflex import candidates as cand
from mtmb_ros.reflex import data, model
from mtmb_ros.reflex.grid_validation import GridValidation
from mtmb_ros.studies.reflex import curves, evaluation
from mtmb_ros.studies.reflex.bench_args import parse_policy
from mtmb_ros.studies.reflex.bench_data import grid_records, training_set, worker_pool
from mtmb_ros.studies.reflex.policy_report import pct, publish, report, seed_spread, uncertainty


def parse(argv=None):
    """Return the checked arguments (mtmb_ros/studies/reflex/bench_args.py)."""
    return parse_policy(argv, __doc__.split('\n')[0])


def main(argv=None):
    args = parse(argv)
    t0 = time.perf_counter()
    threads = model.one_thread()     # noqa: F841 (kept for the run: scoring candidates, see its docstring)
    overrides = yaml.safe_load(args.set) if args.set else {}
    family = evaluation.Family('analytic' if args.analytic else 'talos', args.config, overrides or {})
    os.makedirs(args.out, exist_ok=True)
    with worker_pool(args.jobs) as pool:
        ts, train_episodes = training_set(args, family, pool) if args.train_situations or args.train_folders else (
            None, 0)
        recs = grid_records(args, family, pool)
        sc = family.cfg.scenario
        grids = {'right': cand.grid('right', sc, args.grid), 'both': cand.grid('both', sc, args.both_grid)}
        dense = [r for seed, n in args.train_grids for r in grid_records(args, family, pool, seed, n, 'grid training')]
        if dense:       # every grid contact of these situations is a row, and its episode a training cost
            ds = data.from_grid_records(dense, grids, family.feature_names(), family.name)
            ts = ds if ts is None else data.merge([ts, ds])
            train_episodes += len(ds)
        val = [r for seed, n in args.validate for r in grid_records(args, family, pool, seed, n, 'validation')]
        gv = GridValidation.from_records(val, grids) if val else None
        groups = ts.situations()
        points, below = curves.curve_points(ts, groups, args.curve, args.curve_episodes)
        for b in below:
            print(f'no learning-curve point at {b} episodes: the first training situation has more', flush=True)
        # The full-size model is always trained: it gives the headline figures and the saved model.
        sizes = sorted({p['train_situations'] for p in points} | {len(groups)})
        est = None if args.estimator == 'auto' else args.estimator
        how = {'estimator': est, 'view': args.view, 'grid_validation': gv, 'ensemble': args.ensemble,
               'smoothing': dict(zip(data.HANDS, args.smooth)), 'solutions': args.candidates == 'grid+solutions',
               'hand_rule': args.hand_rule}
        models = {}
        for n in sizes:
            models[n] = model.train(ts.subset(groups[:n]), grids, extra_meta={'train_situations': n}, **how)
            print(f"model on {n} training situations: " + ', '.join(
                f"{h} {m['view']}/{m['estimator']}" for h, m in models[n].meta['hands'].items()), flush=True)
        # Other classifier seeds of the full-size model, each chosen the same way (the figure's spread over them).
        seeded = [models[sizes[-1]]] + [model.train(ts, grids, seed=s, extra_meta={'train_situations': sizes[-1]},
                                                    **how) for s in range(1, args.seeds)]
        outcomes = evaluation.Outcomes(os.path.join(os.path.abspath(args.out), 'test', f'c{family.key()}',
                                                    f'extra-s{args.test_seed}.jsonl'), grids, family, recs)
        picks = {n: [m.select(r['features']) for r in recs] for n, m in models.items()}
        seed_picks = [picks[sizes[-1]]] + [[m.select(r['features']) for r in recs] for m in seeded[1:]]
        frequent = {h: data.most_frequent(ts, h, sc.cell_size) for h in data.HANDS}
        for i in range(len(recs)):
            for sels in list(picks.values()) + seed_picks[1:]:
                outcomes.want(i, 'right', sels[i].right.command)
                outcomes.want(i, 'both', sels[i].both.command)
            for h, fr in frequent.items():
                if fr is not None:
                    outcomes.want(i, h, fr[0])
        outcomes.run(pool)
    avoidable = [i for i, r in enumerate(recs) if any(r['right']) or any(r['both'])]
    n_av = len(avoidable)

    def saved(sels, which):
        """Whether the policy whose selections are ``sels`` saves each avoidable held-out situation."""
        return [outcomes.saves(i, *_choice(sels[i], which)) for i in avoidable]

    def saved_by(n, which):
        return saved(picks[n], which)

    dense_seeds = {seed for seed, _ in args.train_grids}

    def policy_row(n):
        return {'train_situations': n, 'train_rows': int(models[n].meta['rows']),
                'grid_situations': sum(ts.groups[g][0] in dense_seeds for g in groups[:n]),
                **{k: pct(sum(saved_by(n, k)), n_av) for k in ('right', 'both', 'best_of')}}
    curve = [{**policy_row(p['train_situations']), **p} for p in points]
    full = policy_row(sizes[-1])
    random_right = np.mean([np.mean(recs[i]['right']) for i in avoidable]) if n_av else 0.0
    random_both = np.mean([np.mean(recs[i]['both']) for i in avoidable]) if n_av else 0.0
    random_all = (random_right + random_both) / 2     # a hand set at random, then a contact of its grid
    freq = {h: (pct(sum(outcomes.saves(i, h, fr[0]) for i in avoidable), n_av) if fr else None)
            for h, fr in frequent.items()}
    # The one most frequent contact overall: that of the hand set whose contact saved more training situations.
    f_hand = max(data.HANDS, key=lambda h: (frequent[h][1] if frequent[h] else -1, h == 'right'))
    test_episodes = sum(len(r['right']) + len(r['both']) for r in recs) + len(outcomes.known)
    by_seed = [saved(sels, 'best_of') for sels in seed_picks]      # seed 0 first: the reported model
    learned = by_seed[0]
    frequented = [bool(frequent[f_hand]) and outcomes.saves(i, f_hand, frequent[f_hand][0]) for i in avoidable]
    # D-Reflex's test set: the situations with a right-hand contact whose 3 x 3 neighbourhood saves, right hand only.
    robust = [k for k, i in enumerate(avoidable) if cand.robustly_avoidable(recs[i]['right'], args.grid)]
    # And those with a saving block of D-Reflex's physical size (its 3 x 3 window spans 15 cm of its finer grid).
    cells = cand.dreflex_patch_cells(family.cfg.scenario, args.grid)
    patch = [k for k, i in enumerate(avoidable) if cand.patch_avoidable(recs[i]['right'], args.grid, cells)]
    right_saved, fr = saved_by(sizes[-1], 'right'), frequent['right']

    def shares(ks):
        return {'avoidable': len(ks), 'right_pct': pct(sum(right_saved[k] for k in ks), len(ks)),
                'best_of_pct': pct(sum(learned[k] for k in ks), len(ks)),
                'frequent_right_pct': pct(sum(bool(fr) and outcomes.saves(avoidable[k], 'right', fr[0])
                                              for k in ks), len(ks))}
    dreflex = {**shares(robust), 'patch': {'cells': cells, **shares(patch)}}
    # Per avoidable situation, so that held-out sets can be pooled (and their paired test recomputed).
    per_situation = [{'situation': i, 'learned': bool(a), 'frequent': bool(b), 'right': bool(right_saved[k]),
                      'dreflex': k in robust, 'patch': k in patch, 'learned_by_seed': [bool(s[k]) for s in by_seed]}
                     for k, (i, a, b) in enumerate(zip(avoidable, learned, frequented))]
    row = {'bench': 'policy', 'family': family.name, 'train_situations': len(groups),
           'train_episodes': int(train_episodes), 'evals_per_task': args.evals_per_task,
           'grid_training': {'sets': [list(v) for v in args.train_grids], 'situations': len(dense),
                             'episodes': sum(len(r['right']) + len(r['both']) for r in dense)} if dense else None,
           'recipe': {'view': args.view, 'estimator': est, 'ensemble': args.ensemble,
                      'smoothing': dict(zip(data.HANDS, args.smooth)), 'candidates': args.candidates,
                      'hand_rule': args.hand_rule},
           'grid_validation': {'sets': [list(v) for v in args.validate], 'situations': len(gv),
                               'episodes': gv.episodes} if gv is not None else None,
           'training_cost_episodes': int(train_episodes) + (gv.episodes if gv is not None else 0),
           'test_situations': len(recs), 'test_seed': args.test_seed, 'grid': args.grid, 'both_grid': args.both_grid,
           'avoidable': n_av, 'avoidable_right': sum(any(recs[i]['right']) for i in avoidable),
           'avoided_pct_of_avoidable': {k: full[k] for k in ('right', 'both', 'best_of')},
           'random_pct': pct(random_all, 1.0), 'random_pct_by_hands': {'right': pct(random_right, 1.0),
                                                                       'both': pct(random_both, 1.0)},
           'frequent_pct': freq[f_hand], 'frequent_hands': f_hand, 'frequent_pct_by_hands': freq,
           'frequent_contact': {h: (list(fr[0]) if fr else None) for h, fr in frequent.items()},
           'oracle_pct': 100.0 if n_av else None, 'dreflex': dreflex, 'learning_curve': curve,
           'learning_curve_by': {'budgets': args.curve_episodes, 'budgets_below_one_situation': below,
                                 'shares': None if args.curve_episodes else args.curve, 'counts': curves.COUNTS},
           'uncertainty': uncertainty(learned, frequented), 'per_situation': per_situation,
           'seed_spread': seed_spread(by_seed, n_av, seeded),
           'estimators': {h: m['estimator'] for h, m in models[sizes[-1]].meta['hands'].items()},
           'views': {h: m['view'] for h, m in models[sizes[-1]].meta['hands'].items()},
           'selected_by': {h: m['selected_by'] for h, m in models[sizes[-1]].meta['hands'].items()},
           'hand_rule': models[sizes[-1]].hand_rule, 'hand_rules': {n: m.hand_rule for n, m in models.items()},
           'validation': {h: m['validation'] for h, m in models[sizes[-1]].meta['hands'].items()},
           'test_episodes': int(test_episodes), 'minutes': round((time.perf_counter() - t0) / 60, 1)}
    report(row)
    with open(os.path.join(args.out, 'policy.json'), 'w') as f:
        json.dump(row, f, indent=1)
    if args.save_model:
        keys = ('train_episodes', 'evals_per_task', 'avoided_pct_of_avoidable')
        models[sizes[-1]].meta['bench_policy'] = {k: row[k] for k in keys}
        models[sizes[-1]].save(args.save_model)
        print(f'model written to {args.save_model} (metadata: {args.save_model}.json)')
    if args.publish:
        publish(args, row)
    print(json.dumps({k: row[k] for k in ('bench', 'train_situations', 'train_episodes', 'test_situations',
                                          'avoidable', 'avoided_pct_of_avoidable', 'random_pct', 'frequent_pct')}))


def _choice(sel, which):
    c = sel.best if which == 'best_of' else getattr(sel, which)
    return c.hands, c.command


if __name__ == '__main__':
    main()
