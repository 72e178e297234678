"""Does the control rate / physics step change the outcomes? Same tasks and commands under several rates.

Runs the same right-hand grid on the same sampled situations with (a) the default 500 Hz control on 2 ms
physics (the paper's controller rate), (b) 500 Hz control on 1 ms physics (2 substeps) and (c) 1 kHz
control on 1 ms physics (inria_wbc's tests), and reports, against (a), the share of episodes with the same
status, the share that agree on reaching f_max, and the mean |fitness difference|. Situations are prepared
under each configuration (the pre-fault run depends on the rates too).
Usage: python bench/control_rate.py [--situations 6] [--grid 4] [--seed 0] [--jobs 2]
"""

import argparse
import json
import multiprocessing

import numpy as np

from mtmb_ros.config import load_config
from mtmb_ros.scenario.episode import Evaluator
from mtmb_ros.scenario.situation import sample_situation

VARIANTS = {
    '500Hz_2ms': {'simulation': {'timestep': 0.002, 'control_dt': 0.002}},
    '500Hz_1ms': {'simulation': {'timestep': 0.001, 'control_dt': 0.002}},
    '1kHz_1ms': {'simulation': {'timestep': 0.001, 'control_dt': 0.001}},
}


def _run(job):
    variant, i, seed, grid = job
    ev = Evaluator(load_config(overrides=VARIANTS[variant]))
    s = sample_situation(i, seed, ev)
    sc = ev.cfg.scenario
    out = []
    for x in np.linspace(*sc.command_x, grid):
        for z in np.linspace(*sc.command_z, grid):
            r = ev.evaluate(s, 'right', (x, z))
            out.append((r.status, r.fitness, r.wall_time))
    return variant, i, out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--situations', type=int, default=6)
    ap.add_argument('--grid', type=int, default=4)
    ap.add_argument('--seed', type=int, default=0)
    ap.add_argument('--jobs', type=int, default=2)
    args = ap.parse_args(argv)
    jobs = [(v, i, args.seed, args.grid) for v in VARIANTS for i in range(args.situations)]
    res = {v: {} for v in VARIANTS}
    with multiprocessing.get_context('spawn').Pool(max(1, args.jobs)) as pool:
        for v, i, out in pool.imap_unordered(_run, jobs):
            res[v][i] = out
    ref = [e for i in sorted(res['500Hz_2ms']) for e in res['500Hz_2ms'][i]]
    fmax = 10.0
    print(f'{args.situations} situations x {args.grid}x{args.grid} right-hand targets, seed {args.seed}')
    print(f'{"variant":10s} {"same status":>11s} {"same saved":>10s} {"|dfit| s":>8s} {"saved":>6s} {"wall s/ep":>9s}')
    for v in VARIANTS:
        eps = [e for i in sorted(res[v]) for e in res[v][i]]
        same = np.mean([a[0] == b[0] for a, b in zip(eps, ref)])
        same_saved = np.mean([(a[1] >= fmax) == (b[1] >= fmax) for a, b in zip(eps, ref)])
        dfit = np.mean([abs(a[1] - b[1]) for a, b in zip(eps, ref)])
        saved = sum(a[1] >= fmax for a in eps)
        wall = np.mean([a[2] for a in eps])
        print(f'{v:10s} {100 * same:10.1f}% {100 * same_saved:9.1f}% {dfit:8.3f} {saved:6d} {wall:9.2f}')
        print(json.dumps({'bench': 'control_rate', 'variant': v, 'same_status_pct': round(100 * same, 1),
                          'same_saved_pct': round(100 * same_saved, 1), 'mean_abs_fitness_diff': round(dfit, 3),
                          'saved': int(saved), 'episodes': len(eps), 'wall_s_per_episode': round(wall, 3)}))


if __name__ == '__main__':
    main()
