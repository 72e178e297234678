"""Fidelity figure: is there a search problem? D-Reflex's right-hand grid on sampled situations.

For each situation, evaluate a G x G grid of right-hand targets over the command range (D-Reflex: 21 x 21
over X in [-0.75, 0.75] m, Z in [0.25, 1.75] m, 7 cm in front of the wall) and report the share of
situations with at least one contact reaching f_max, the share of all contacts that do, and the histogram of
stop statuses. Usage: python bench/fidelity.py [--situations 20] [--grid 21] [--seed 0] [--config FILE]
"""

import argparse
import collections
import json
import time

import numpy as np

from mtmb_ros.config import load_config
from mtmb_ros.scenario.episode import Evaluator
from mtmb_ros.scenario.situation import sample_situations


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--situations', type=int, default=20)
    ap.add_argument('--grid', type=int, default=21)
    ap.add_argument('--seed', type=int, default=0)
    ap.add_argument('--config', default=None)
    args = ap.parse_args(argv)
    cfg = load_config(args.config)
    ev = Evaluator(cfg)
    t0 = time.perf_counter()
    sits = sample_situations(args.situations, args.seed, evaluator=ev)
    t_sample = time.perf_counter() - t0
    sc = cfg.scenario
    xs = np.linspace(*sc.command_x, args.grid)
    zs = np.linspace(*sc.command_z, args.grid)
    status = collections.Counter()
    saved_sit, n_ok, n = 0, 0, 0
    t1 = time.perf_counter()
    for s in sits:
        ok_here = 0
        for x in xs:
            for z in zs:
                r = ev.evaluate(s, 'right', (x, z))
                status[r.status] += 1
                n += 1
                ok_here += r.fitness >= sc.max_time
        n_ok += ok_here
        saved_sit += ok_here > 0
        print(f'situation {s.id:3d} ({s.faults}; wall {s.wall.distance:.2f} m, {s.wall.angle:+.2f} rad): '
              f'{ok_here}/{len(xs) * len(zs)} reach {sc.max_time:g} s', flush=True)
    t_eval = time.perf_counter() - t1
    out = {'bench': 'fidelity', 'situations': len(sits), 'grid': args.grid, 'episodes': n,
           'situations_saved_pct': 100.0 * saved_sit / max(len(sits), 1),
           'contacts_saved_pct': 100.0 * n_ok / max(n, 1), 'statuses': dict(status),
           'episode_wall_s': t_eval / max(n, 1), 'sampling_wall_s': t_sample}
    print(f"situations with a saving contact: {out['situations_saved_pct']:.1f}%  "
          f"contacts that save: {out['contacts_saved_pct']:.1f}%  statuses: {dict(status)}")
    print(json.dumps(out))


if __name__ == '__main__':
    main()
