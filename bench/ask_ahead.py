#!/usr/bin/env python3
"""Does asking ahead for many workers change MTMB-MAP-Elites' results? 1 against N asks out, analytic family.

    .venv/bin/python bench/ask_ahead.py --publish results/published/scale

The optimizer node's loop without its transport: an :class:`~mtmb_ros.experiment.runner.Experiment` (the same
ask, record and log as ``optimizer_node``) keeps ``--workers`` asks out, as the node does with that many idle
workers, and the results come back in a seeded random order (workers of varying speed); each result told asks
the next one from the archives as they are then. With 1 it is the paper's sequential loop. Each seed of
``--seeds`` runs both; ``--situations`` situations x 125 evaluations a task (MTMB-MAP-Elites' own seed and the
family's situations fixed per seed). Prints the metrics of both and exact two-sided Mann-Whitney tests
(``mtmb_ros.studies.comparison.stats``); ``--publish DIR`` writes DIR/ask_ahead.json.
"""

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time

import numpy as np

from mtmb_ros.config import config_from_dict, raw_config
from mtmb_ros.experiment import evaluators, runner
from mtmb_ros.studies.speed.one_against_n import collect, compare, METRICS, publish_line, table


def parse() -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    p.add_argument('--workers', type=int, default=32, help='asks out at once, against 1')
    p.add_argument('--seeds', type=int, default=10)
    p.add_argument('--situations', type=int, default=20)
    p.add_argument('--per-task', type=int, default=125)
    p.add_argument('--publish', default=None, metavar='DIR')
    return p.parse_args()


def run(folder: str, situations: int, budget: int, seed: int, out: int) -> dict:
    """One experiment with ``out`` asks running at once; return its summary's metrics."""
    raw = raw_config(None)
    raw['experiment'].update(family='analytic', situations=situations, budget=budget, seed=seed,
                             situation_seed=seed, results_root=os.path.dirname(folder))
    cfg = config_from_dict(raw)
    exp = runner.Experiment(folder, cfg)
    evaluate = evaluators.analytic_evaluator(evaluators.analytic_family(cfg))
    order = np.random.default_rng([seed, out])           # which running ask comes back next
    running: list = []
    while not exp.done:
        while len(running) < out:
            a = exp.next_ask()
            if a is None:
                break
            running.append(a)
        if not running:
            break
        a = running.pop(int(order.integers(len(running))))
        exp.record(a, evaluate(exp.task_of(a), exp.command_of(a), a.genome), f'/worker_{len(running)}')
    summary = exp.finish(plots=False)
    return {m: summary[m] for m in METRICS}


def main() -> int:
    args = parse()
    tmp = tempfile.mkdtemp(prefix='mtmb-ask-ahead-')
    budget = 2 * args.situations * args.per_task
    runs: dict = {'1': [], str(args.workers): []}
    t0 = time.time()
    for seed in range(1, args.seeds + 1):
        for out in (1, args.workers):
            runs[str(out)].append(run(os.path.join(tmp, f'w{out}-s{seed}'), args.situations, budget, seed, out))
    shutil.rmtree(tmp, ignore_errors=True)
    n = str(args.workers)
    values = collect(runs)
    result = {'bench': 'ask_ahead', 'workers': [1, args.workers], 'seeds': args.seeds,
              'situations': args.situations, 'tasks': 2 * args.situations, 'budget': budget, 'values': values,
              **compare(values, '1', n), 'wall_s': round(time.time() - t0, 1), 'commit': _commit()}
    print('\n'.join(table(result, '1', n)))
    line = json.dumps(result)
    print(line)
    if args.publish:
        publish_line(args.publish, 'ask_ahead.json', line)
    return 0


def _commit() -> str:
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    return subprocess.run(['git', '-C', root, 'rev-parse', 'HEAD'], capture_output=True, text=True).stdout.strip()


if __name__ == '__main__':
    sys.exit(main())
