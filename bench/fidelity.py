"""Fidelity figure: is there a search problem? D-Reflex's right-hand grid on sampled situations.

For each situation, evaluate a G x G grid of right-hand targets over the command range (D-Reflex: 21 x 21
over X in [-0.75, 0.75] m, Z in [0.25, 1.75] m, 7 cm in front of the wall) and report the share of
situations with at least one contact reaching f_max, the share of all contacts that do, and the histogram of
stop statuses. Usage: python bench/fidelity.py [--situations 20] [--grid 21] [--seed 0] [--jobs 2] [--config FILE]
(--jobs runs situations in that many processes; each prints its line as it finishes.)
"""

import argparse
import collections
import json
import multiprocessing
import time

import numpy as np

from mtmb_ros.config import load_config
from mtmb_ros.scenario.episode import Evaluator
from mtmb_ros.scenario.situation import sample_situation


def _run_situation(job):
    """Evaluate the grid on one situation (in a worker process); return its counts."""
    i, seed, grid, config = job
    cfg = load_config(config)
    ev = Evaluator(cfg)
    t0 = time.perf_counter()
    s = sample_situation(i, seed, ev)
    t_sample = time.perf_counter() - t0
    sc = cfg.scenario
    status = collections.Counter()
    ok = 0
    t1 = time.perf_counter()
    for x in np.linspace(*sc.command_x, grid):
        for z in np.linspace(*sc.command_z, grid):
            r = ev.evaluate(s, 'right', (x, z))
            status[r.status] += 1
            ok += r.fitness >= sc.max_time
    line = (f'situation {s.id:3d} ({s.faults}; wall {s.wall.distance:.2f} m, {s.wall.angle:+.2f} rad): '
            f'{ok}/{grid * grid} reach {sc.max_time:g} s; {dict(status)}')
    return line, ok, dict(status), t_sample, time.perf_counter() - t1


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--situations', type=int, default=20)
    ap.add_argument('--grid', type=int, default=21)
    ap.add_argument('--seed', type=int, default=0)
    ap.add_argument('--jobs', type=int, default=1)
    ap.add_argument('--config', default=None)
    args = ap.parse_args(argv)
    jobs = [(i, args.seed, args.grid, args.config) for i in range(args.situations)]
    status = collections.Counter()
    saved_sit, n_ok, t_sample, t_eval = 0, 0, 0.0, 0.0
    t0 = time.perf_counter()
    with multiprocessing.get_context('spawn').Pool(max(1, args.jobs)) as pool:
        for line, ok, st, ts, te in pool.imap(_run_situation, jobs):
            print(line, flush=True)
            status.update(st)
            n_ok += ok
            saved_sit += ok > 0
            t_sample += ts
            t_eval += te
    n = sum(status.values())
    out = {'bench': 'fidelity', 'situations': args.situations, 'grid': args.grid, 'episodes': n,
           'situations_saved_pct': 100.0 * saved_sit / max(args.situations, 1),
           'contacts_saved_pct': 100.0 * n_ok / max(n, 1), 'statuses': dict(status),
           'episode_wall_s': t_eval / max(n, 1), 'sampling_wall_s': t_sample,
           'elapsed_s': time.perf_counter() - t0, 'jobs': args.jobs}
    print(f"situations with a saving contact: {out['situations_saved_pct']:.1f}%  "
          f"contacts that save: {out['contacts_saved_pct']:.1f}%  statuses: {dict(status)}")
    print(json.dumps(out))


if __name__ == '__main__':
    main()
