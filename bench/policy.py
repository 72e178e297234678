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
   sizes: the learning curve) and picks, per held-out situation, the best right-hand and both-hands contact.
   Its estimator and view are chosen on ``--validate SEED:N`` situations, simulated on the same grids as the
   held-out ones (mtmb_ros/reflex/grid_validation.py; their episodes count as training cost), and it picks among
   the grids; without ``--validate``, by grouped cross-validation on the training rows, and among the grids
   and the training solutions (contacts off the grid are simulated). ``best_of`` is the contact the policy
   offers: its hand rule's (the more probable of the two, or one hand set always: ``--hand-rule``, or chosen on
   the validation grids; without either the more probable). The frequent baseline is the contact (20 cm bins)
   that saved the most training situations, simulated on every held-out one. ``dreflex`` is the right hand's
   (and the offered contact's) share of the situations avoidable by D-Reflex's rule (a contact whose 3 x 3 grid
   neighbourhood all saves), its 75%'s base; ``dreflex.patch`` the same over the situations with a saving block
   of D-Reflex's physical size (its 3 x 3 window spans 15 cm of its 21 x 21 grid: 2 x 2 cells of an 11 x 11).

Everything is kept under ``--out`` (training experiments resume from their logs, grid outcomes are cached per
situation; names carry a hash of the physics and task configuration, so another ``--config`` / ``--set`` never
mixes with them), so running it again resumes. It prints a table and one JSON line, and writes ``policy.json`` (and,
with ``--publish DIR``, copies it, the model's metadata and the training summaries there). ``--save-model``
writes the model trained on all training situations (the file ``reflex_node`` loads).
"""

import argparse
import json
import multiprocessing
import os
import shutil
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.dirname(HERE))

import numpy as np  # noqa: E402
import yaml  # noqa: E402

from mtmb_ros.experiment import results as res  # noqa: E402
from mtmb_ros.procs import die_with_parent  # noqa: E402
from mtmb_ros.reflex import candidates as cand  # noqa: E402
from mtmb_ros.reflex import data, evaluation, model, store, views  # noqa: E402
from mtmb_ros.reflex.grid_validation import GridValidation, HAND_RULES  # noqa: E402


def parse(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    p.add_argument('--out', default='results/policy', help='working folder (resumed if it exists)')
    p.add_argument('--train-situations', type=int, default=50, help='generated training situations (0: none)')
    p.add_argument('--train-seed', type=int, default=100, help='situation seed of the first training chunk')
    p.add_argument('--chunk', type=int, default=5, help='training situations per MTMB-MAP-Elites experiment')
    p.add_argument('--evals-per-task', type=int, default=125)
    p.add_argument('--train-folders', nargs='*', default=[], help='results folders to train on as well')
    p.add_argument('--test-situations', type=int, default=20)
    p.add_argument('--test-seed', type=int, default=1000)
    p.add_argument('--grid', type=int, default=11, help='right-hand grid per axis (>= 2)')
    p.add_argument('--both-grid', type=int, default=4, help='both-hands grid per axis (>= 2)')
    p.add_argument('--validate', nargs='*', default=[], metavar='SEED:N',
                   help='choose the model on the first N situations of seed SEED, simulated on the grids')
    p.add_argument('--train-grids', nargs='*', default=[], metavar='SEED:N',
                   help='train on the first N situations of seed SEED as well, simulated on the grids (dense labels)')
    p.add_argument('--curve', type=int, default=4, help='learning-curve sizes (nested subsets of the training)')
    p.add_argument('--estimator', default='auto', choices=('auto',) + model.ESTIMATORS)
    p.add_argument('--view', default=None, choices=views.VIEWS, help='force the view (default: chosen)')
    p.add_argument('--ensemble', type=int, default=1, help='average this many classifier seeds per model')
    p.add_argument('--smooth', type=float, nargs=2, default=[0.0, 0.0], metavar=('RIGHT', 'BOTH'),
                   help='rank contacts by the mean P(saved) around them (mtmb_ros/reflex/robust.py), sigma in m')
    p.add_argument('--hand-rule', default=None, choices=HAND_RULES,
                   help='force the contact offered first (default: chosen on --validate, else the more probable)')
    p.add_argument('--candidates', default='grid+solutions', choices=('grid', 'grid+solutions'),
                   help='what the policy chooses among without --validate (with it: the grids)')
    p.add_argument('--seeds', type=int, default=1,
                   help='train the full-size model with this many classifier seeds (0..K-1): the spread of the figure')
    p.add_argument('--jobs', type=int, default=2)
    p.add_argument('--store', default=None, metavar='DIR',
                   help='outcome store (grid situations, training folders) read before simulating and added to '
                        'after (mtmb_ros/reflex/store.py; e.g. results/published/policy/store)')
    p.add_argument('--config', default=None)
    p.add_argument('--set', default=None, help='YAML mapping of config sections overriding the config')
    p.add_argument('--analytic', action='store_true', help='the analytic family (tooling check, not a result)')
    p.add_argument('--save-model', default=None, metavar='FILE', help='write the model of all training situations')
    p.add_argument('--publish', default=None, metavar='DIR', help='copy the small outputs into DIR')
    args = p.parse_args(argv)
    if args.grid < 2 or args.both_grid < 2 or min(args.curve, args.chunk, args.jobs, args.seeds, args.ensemble) < 1:
        p.error('--grid, --both-grid >= 2 and --curve, --chunk, --jobs, --seeds, --ensemble >= 1 are required')
    if not all(0 <= v < 1 for v in args.smooth):
        p.error(f'--smooth takes two sigmas in metres in [0, 1), got {args.smooth}')
    n_chunks = -(-args.train_situations // args.chunk)
    if args.train_seed <= args.test_seed < args.train_seed + n_chunks:
        p.error(f'--test-seed {args.test_seed} is one of the training seeds')
    if not args.train_situations and not args.train_folders and not args.train_grids:
        p.error('no training data: --train-situations > 0, --train-folders or --train-grids')
    for flag in ('validate', 'train_grids'):
        try:
            setattr(args, flag, [(int(a), int(b)) for a, b in (v.split(':') for v in getattr(args, flag))])
        except ValueError:
            p.error(f'--{flag.replace("_", "-")} takes SEED:N pairs of integers, got {" ".join(getattr(args, flag))}')
    dense = {seed for seed, _ in args.train_grids}
    for flag, seed, n in [('validate', *v) for v in args.validate] + [('train-grids', *v) for v in args.train_grids]:
        if n < 1 or seed == args.test_seed or args.train_seed <= seed < args.train_seed + n_chunks or (
                flag == 'validate' and seed in dense):
            p.error(f'--{flag} {seed}:{n}: N >= 1, and the seed neither the held-out, a training nor a '
                    'grid-training seed')
    return args


# What a training folder resumes from (kept by --store): its evaluation log, situations and features.
STORED_FILES = (res.LOG, 'situations.json', evaluation.FEATURES_FILE)


def _pool(args):
    return multiprocessing.get_context('spawn').Pool(max(1, args.jobs), initializer=die_with_parent)


def training_set(args, family, pool):
    """Run (or resume) the training experiments; return the training set and its episode count."""
    out = os.path.abspath(args.out)
    jobs = []
    for c in range(-(-args.train_situations // args.chunk)):
        n = min(args.chunk, args.train_situations - c * args.chunk)
        seed = args.train_seed + c
        folder = os.path.join(out, 'train', f'mtmb-ss{seed}-n{n}-e{args.evals_per_task}-c{family.key()}')
        jobs.append((family, folder, seed, n, args.evals_per_task * 2 * n, os.path.join(out, '.situations')))
        if args.store and store.restore_folder(args.store, family.key(), folder, STORED_FILES):
            print(f'training {os.path.basename(folder)}: restored from the store', flush=True)
    sets, episodes = [], 0
    for r in pool.imap(evaluation.train_chunk, jobs):
        if args.store:
            store.save_folder(args.store, family.key(), r['folder'], STORED_FILES)
        seed, names, feats = evaluation.read_features(r['folder'])
        rows = list(_log(r['folder']))
        sets.append(data.from_log_rows(rows, lambda k, feats=feats: feats.get(k[1]), seed, names, family.f_max,
                                       family.name))
        episodes += r['episodes']
        print(f"training {os.path.basename(r['folder'])}: {r['episodes']} episodes ({r['new_episodes']} run now, "
              f"{r['minutes']:.1f} min)", flush=True)
    if args.train_folders:
        sets.append(data.from_folders(args.train_folders, family.cfg))
        episodes += sum(len(list(_log(f))) for f in args.train_folders)
    return data.merge(sets), episodes


def _log(folder):
    return res.read_log(os.path.join(folder, res.LOG))


def test_records(args, family, pool, seed=None, n=None, label='held-out'):
    """Return the grid outcomes of ``n`` situations of ``seed`` (the held-out ones by default; cached).

    With ``--store``, situations held there are read instead of simulated, and each one simulated is added.
    """
    seed, n = (args.test_seed, args.test_situations) if seed is None else (seed, n)
    folder = os.path.join(os.path.abspath(args.out), 'test', f'c{family.key()}')
    paths = [os.path.join(folder, f's{seed}-{i}-g{args.grid}-b{args.both_grid}.json') for i in range(n)]
    stored = store.read(args.store, family.key(), seed, args.grid, args.both_grid) if args.store else {}
    for i, path in enumerate(paths):
        if i in stored and not os.path.exists(path):
            os.makedirs(folder, exist_ok=True)
            res.write_json(path, stored[i])
    jobs = [(family, seed, i, args.grid, args.both_grid, path) for i, path in enumerate(paths)]
    recs = []
    for r in pool.imap(evaluation.test_grid, jobs):
        recs.append(r)
        if args.store and r['situation'] not in stored:
            store.write(args.store, family.key(), [r])
        print(f"{label} situation {seed}/{r['situation']}: saving contacts right {sum(r['right'])}/"
              f"{len(r['right'])}, both {sum(r['both'])}/{len(r['both'])}", flush=True)
    return recs


def pct(a, b):
    return round(100.0 * a / b, 1) if b else None


def main(argv=None):
    args = parse(argv)
    t0 = time.perf_counter()
    threads = model.one_thread()     # noqa: F841 (kept for the run: scoring candidates, see its docstring)
    overrides = yaml.safe_load(args.set) if args.set else {}
    family = evaluation.Family('analytic' if args.analytic else 'talos', args.config, overrides or {})
    os.makedirs(args.out, exist_ok=True)
    with _pool(args) as pool:
        ts, train_episodes = training_set(args, family, pool) if args.train_situations or args.train_folders else (
            None, 0)
        recs = test_records(args, family, pool)
        sc = family.cfg.scenario
        grids = {'right': cand.grid('right', sc, args.grid), 'both': cand.grid('both', sc, args.both_grid)}
        dense = [r for seed, n in args.train_grids for r in test_records(args, family, pool, seed, n, 'grid training')]
        if dense:       # every grid contact of these situations is a row, and its episode a training cost
            ds = data.from_grid_records(dense, grids, family.feature_names(), family.name)
            ts = ds if ts is None else data.merge([ts, ds])
            train_episodes += len(ds)
        val = [r for seed, n in args.validate for r in test_records(args, family, pool, seed, n, 'validation')]
        gv = GridValidation.from_records(val, grids) if val else None
        groups = ts.situations()
        sizes = sorted({max(1, round(len(groups) * k / args.curve)) for k in range(1, args.curve + 1)})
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
    curve = [policy_row(n) for n in sizes]
    full = curve[-1]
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


def seed_spread(by_seed, n_av, seeded):
    """Return the full-size model's best-of share per classifier seed (seed 0 is the reported one), and its spread."""
    return {**spread([pct(sum(s), n_av) for s in by_seed]),
            'choices': [{h: f"{m.meta['hands'][h]['view']}/{m.meta['hands'][h]['estimator']}" for h in m.views}
                        | {'hand_rule': m.hand_rule} for m in seeded]}


def spread(shares):
    """Return per-seed ``shares`` (percent, None where nothing was avoidable) with their median, min and max."""
    known = [v for v in shares if v is not None]
    return {'seeds': len(shares), 'best_of': shares, 'median': float(np.median(known)) if known else None,
            'min': min(known) if known else None, 'max': max(known) if known else None}


def uncertainty(learned, frequent):
    """Return the 95% intervals of the learned (best of) and most frequent shares, and their paired test.

    Each list holds, per avoidable held-out situation, whether that contact saved it. The comparison is paired
    (the same situations): McNemar's exact test, a two-sided binomial test of the situations only one saves.
    """
    from scipy.stats import binomtest

    def ci(hits):
        if not hits:
            return None
        lo, hi = binomtest(sum(hits), len(hits)).proportion_ci(method='wilson')
        return [round(100 * float(lo), 1), round(100 * float(hi), 1)]
    only_l = sum(a and not b for a, b in zip(learned, frequent))
    only_f = sum(b and not a for a, b in zip(learned, frequent))
    p = binomtest(only_l, only_l + only_f).pvalue if only_l + only_f else 1.0
    return {'best_of_ci95': ci(learned), 'frequent_ci95': ci(frequent), 'learned_only': only_l,
            'frequent_only': only_f, 'paired_p': round(float(p), 3)}


def _choice(sel, which):
    c = sel.best if which == 'best_of' else getattr(sel, which)
    return c.hands, c.command


def report(row):
    def f(v):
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
    print('\nlearning curve (best of, % of the avoidable):  '
          + ', '.join(f"{c['train_situations']} situations: {f(c['best_of'])}" for c in row['learning_curve']))
    sp = row['seed_spread']
    if sp['seeds'] > 1:
        print(f"over {sp['seeds']} classifier seeds (best of): {', '.join(f(v) for v in sp['best_of'])}; median "
              f"{f(sp['median'])}, range {f(sp['min'])}-{f(sp['max'])}")
    print(f"estimators: {row['estimators']}; views: {row['views']}; hand rule: {row['hand_rule']}; "
          f"{row['test_episodes']} held-out episodes; {row['minutes']} min")


def publish(args, row):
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


if __name__ == '__main__':
    main()
