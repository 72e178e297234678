#!/usr/bin/env python3
"""What one checkpoint of a large archive costs the optimizer: archives.json written by json.dump and by json.dumps.

    .venv/bin/python bench/checkpoint_cost.py [--situations 50] [--budget 6000] [--repeats 15]

Runs MTMB-MAP-Elites in-process on the analytic family (``--situations`` situations, both hand sets) to get
archives of thousands of elites, then times, alternately, ``--repeats`` times each: building the archives'
list (``Experiment.archives()``), writing it with ``json.dump(obj, f)`` (what ``results.write_json`` did:
the pure-Python encoder, always) and with ``f.write(json.dumps(obj))`` (what it does: the C encoder). The
optimizer checkpoints at most once a second (``experiment.checkpoint_every``), so these are per-second costs of
a running experiment. Prints medians, the ratio, and one JSON line.
"""

import argparse
import json
import os
import statistics
import tempfile
import time

from mtmb_ros.config import config_from_dict, raw_config
from mtmb_ros.experiment import evaluators, runner


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    p.add_argument('--situations', type=int, default=50)
    p.add_argument('--budget', type=int, default=6000)
    p.add_argument('--repeats', type=int, default=15)
    args = p.parse_args()
    raw = raw_config(None)
    raw['experiment'].update(family='analytic', situations=args.situations, budget=args.budget)
    cfg = config_from_dict(raw)
    tmp = tempfile.mkdtemp(prefix='mtmb-checkpoint-')
    exp = runner.Experiment(os.path.join(tmp, 'x'), cfg)
    runner.run_serial(exp, evaluators.analytic_evaluator(evaluators.analytic_family(cfg)))
    path = os.path.join(tmp, 'archives.json')
    times: dict = {'archives': [], 'dump': [], 'dumps': []}
    for _ in range(args.repeats):
        t = time.perf_counter()
        obj = exp.archives()
        times['archives'].append(time.perf_counter() - t)
        t = time.perf_counter()
        with open(path, 'w') as f:
            json.dump(obj, f)
        times['dump'].append(time.perf_counter() - t)
        t = time.perf_counter()
        with open(path, 'w') as f:
            f.write(json.dumps(obj))
        times['dumps'].append(time.perf_counter() - t)
    exp.finish(plots=False)
    med = {k: statistics.median(v) * 1000 for k, v in times.items()}
    ratio = statistics.median(a / b for a, b in zip(times['dump'], times['dumps']))
    elites = sum(len(t['elites']) for t in obj)
    print(f'{elites} elites, {os.path.getsize(path) / 1e6:.2f} MB: archives() {med["archives"]:.1f} ms, '
          f'json.dump {med["dump"]:.1f} ms, json.dumps {med["dumps"]:.1f} ms, dump / dumps {ratio:.2f}x')
    print(json.dumps({'bench': 'checkpoint_cost', 'elites': elites, 'bytes': os.path.getsize(path),
                      'median_ms': med, 'dump_over_dumps': round(ratio, 3), 'repeats': args.repeats,
                      'load': [round(x, 2) for x in os.getloadavg()]}))


if __name__ == '__main__':
    main()
