#!/usr/bin/env python3
"""The four algorithms on the analytic task family, in-process, many replications in seconds.

    .venv/bin/python bench/analytic_compare.py [--situations 10] [--per-task 125] [--seeds 10]

Prints mean +- std (over seeds) of % tasks solved and solutions per solved task, and one JSON line. The
analytic family (mtmb_ros/qd/analytic.py) only imitates the structure of the Talos problem: these figures
check the algorithms, they say nothing about Talos.
"""

import argparse
import json
import time

import numpy as np

from mtmb_ros.qd import make_algorithm
from mtmb_ros.qd.analytic import AnalyticFamily, run_on_family
from mtmb_ros.qd.metrics import summarize
from mtmb_ros.qd.space import make_tasks


def run(name, seed, situations, per_task, family_seed):
    tasks = make_tasks(situations)
    fam = AnalyticFamily(situations, family_seed)
    alg = make_algorithm(name, tasks, per_task * len(tasks), seed, fam.cfg.f_max)
    run_on_family(alg, fam, tasks)
    return summarize(alg.archive)


def main():
    p = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    p.add_argument('--situations', type=int, default=10)
    p.add_argument('--per-task', type=int, default=125)
    p.add_argument('--seeds', type=int, default=10)
    p.add_argument('--family-seed', type=int, default=1)
    args = p.parse_args()
    out = {}
    print(f'{"algorithm":10s} {"% solved":>14s} {"sol/solved":>13s} {"s/run":>6s}')
    for name in ('mtmb', 'random', 'grid', 'taskwise'):
        t0 = time.perf_counter()
        res = [run(name, s, args.situations, args.per_task, args.family_seed) for s in range(args.seeds)]
        dt = (time.perf_counter() - t0) / args.seeds
        solved = np.array([r['tasks_solved_pct'] for r in res])
        sols = np.array([r['solutions_per_solved_task'] for r in res])
        out[name] = {'tasks_solved_pct': [solved.mean(), solved.std(ddof=1)],
                     'solutions_per_solved_task': [sols.mean(), sols.std(ddof=1)]}
        print(f'{name:10s} {solved.mean():6.1f} +- {solved.std(ddof=1):4.1f} {sols.mean():5.2f} +- '
              f'{sols.std(ddof=1):4.2f} {dt:6.2f}')
    print(json.dumps({'bench': 'analytic_compare', 'situations': args.situations, 'per_task': args.per_task,
                      'seeds': args.seeds, **out}))


if __name__ == '__main__':
    main()
