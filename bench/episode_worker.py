"""One side of bench/episode_cost.py: evaluate episodes read as JSON lines on stdin, one JSON line out each.

Run as a script with ``PYTHONPATH`` naming the source tree to measure (today's, or an exported reference
commit), so that ``mtmb_ros`` is that tree's. It uses only the API every version since the reference has:
``load_config``, ``sample_situation`` and ``Evaluator.evaluate``.
Usage: python bench/episode_worker.py --situations N --seed S [--set JSON]  (then JSON lines on stdin)
"""

import argparse
import json
import os
import sys
import time


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--situations', type=int, required=True)
    ap.add_argument('--seed', type=int, default=0)
    ap.add_argument('--set', default='{}', help='config overrides, a JSON mapping of sections')
    args = ap.parse_args()
    # The JSON lines get their own copy of stdout; the process's stdout (fd 1) goes to stderr, so that what a
    # library prints from C (OSQP's error messages, say) never lands in the protocol.
    out = os.fdopen(os.dup(1), 'w')
    os.dup2(2, 1)
    import mtmb_ros
    from mtmb_ros.config import load_config
    from mtmb_ros.experiment.situations import sample_situation
    from mtmb_ros.scenario.episode import Evaluator
    ev = Evaluator(load_config(overrides=json.loads(args.set)))
    sits = [sample_situation(i, args.seed, ev) for i in range(args.situations)]
    print(json.dumps({'ready': os.path.dirname(os.path.dirname(os.path.abspath(mtmb_ros.__file__)))}), file=out,
          flush=True)
    for line in sys.stdin:
        job = json.loads(line)
        c0, t0 = time.process_time(), time.perf_counter()
        r = ev.evaluate(sits[job['situation']], job['hands'], job['command'])
        cpu, wall = time.process_time() - c0, time.perf_counter() - t0
        steps = int(round((r.fitness - sits[job['situation']].fault_time) / ev.cfg.sim.control_dt))
        print(json.dumps({'status': r.status, 'fitness': r.fitness, 'cells': r.cells, 'cpu': cpu, 'wall': wall,
                          'steps': steps}), file=out, flush=True)


if __name__ == '__main__':
    main()
