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

import yaml

from mtmb_ros.reflex import model
from mtmb_ros.studies.reflex import evaluation
from mtmb_ros.studies.reflex.bench_args import parse_policy
from mtmb_ros.studies.reflex.bench_data import worker_pool
from mtmb_ros.studies.reflex.policy_report import publish, report
from mtmb_ros.studies.reflex.policy_run import measure, simulate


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
        run = simulate(args, family, pool)      # mtmb_ros/studies/reflex/policy_run.py
    row = measure(args, run, round((time.perf_counter() - t0) / 60, 1))
    report(row)
    with open(os.path.join(args.out, 'policy.json'), 'w') as f:
        json.dump(row, f, indent=1)
    if args.save_model:
        keys = ('train_episodes', 'evals_per_task', 'avoided_pct_of_avoidable')
        run.full().meta['bench_policy'] = {k: row[k] for k in keys}
        run.full().save(args.save_model)
        print(f'model written to {args.save_model} (metadata: {args.save_model}.json)')
    if args.publish:
        publish(args, row)
    print(json.dumps({k: row[k] for k in ('bench', 'train_situations', 'train_episodes', 'test_situations',
                                          'avoidable', 'avoided_pct_of_avoidable', 'random_pct', 'frequent_pct')}))


if __name__ == '__main__':
    main()
