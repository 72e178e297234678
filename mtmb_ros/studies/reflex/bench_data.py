"""The reflex benches' simulated data: training experiments and dense-grid situations, kept under a folder.

bench/policy.py, bench/policy_cv.py and bench/policy_grids.py read them through these functions, so that they
share one cache: training experiments under ``<out>/train/`` (resumed from their logs), grid outcomes under
``<out>/test/c<key>/`` (one JSON file a situation), both named by a hash of the physics and task configuration;
and, with a ``--store``, the outcome store (:mod:`mtmb_ros.studies.reflex.store`) read before simulating and added to
after. ``args`` is bench/policy.py's arguments (:func:`mtmb_ros.studies.reflex.bench_args.parse_policy`); the grids
need only ``out``, ``grid``, ``both_grid`` and ``store`` of them.
"""

import argparse
import multiprocessing
from multiprocessing.pool import Pool
import os
from typing import Callable, List, Mapping, Optional, Tuple

import numpy as np

from mtmb_ros.experiment import results as res
from mtmb_ros.experiment.log_row import LogJson
from mtmb_ros.procs import die_with_parent
from mtmb_ros.reflex import data
from mtmb_ros.reflex.data import GridRecord, TrainingSet
from . import evaluation, store
from .evaluation import Family

#: What a training folder resumes from (kept by --store): its evaluation log, situations and features.
STORED_FILES = (res.LOG, 'situations.json', evaluation.FEATURES_FILE)


def worker_pool(jobs: int) -> Pool:
    """Return a pool of ``jobs`` (at least one) fresh processes that die with this one."""
    return multiprocessing.get_context('spawn').Pool(max(1, jobs), initializer=die_with_parent)


def read_log(folder: str) -> List[LogJson]:
    """Return the evaluation log of results folder ``folder``, row by row."""
    return res.read_log(os.path.join(folder, res.LOG))


def _features_of(feats: Mapping[int, np.ndarray]) -> Callable[[data.Key], Optional[np.ndarray]]:
    """Return the features of a log row's situation (key: seed, situation id), None if unknown."""
    return lambda key: feats.get(key[1])


def training_set(args: argparse.Namespace, family: Family, pool: Pool) -> Tuple[TrainingSet, int]:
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
        rows = list(read_log(r['folder']))
        sets.append(data.from_log_rows(rows, _features_of(feats), seed, names, family.f_max, family.name))
        episodes += r['episodes']
        print(f"training {os.path.basename(r['folder'])}: {r['episodes']} episodes ({r['new_episodes']} run now, "
              f"{r['minutes']:.1f} min)", flush=True)
    if args.train_folders:
        sets.append(data.from_folders(args.train_folders, family.cfg))
        episodes += sum(len(list(read_log(f))) for f in args.train_folders)
    return data.merge(sets), episodes


def grid_records(args: argparse.Namespace, family: Family, pool: Pool, seed: Optional[int] = None,
                 n: Optional[int] = None, label: str = 'held-out') -> List[GridRecord]:
    """Return the grid outcomes of ``n`` situations of ``seed`` (the held-out ones by default; cached).

    With ``--store``, situations held there are read instead of simulated, and each one simulated is added.
    """
    seed, n = (args.test_seed, args.test_situations) if seed is None else (seed, n)
    folder = os.path.join(os.path.abspath(args.out), 'test', f'c{family.key()}')
    paths = [os.path.join(folder, f's{seed}-{i}-g{args.grid}-b{args.both_grid}.json') for i in range(int(n or 0))]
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
