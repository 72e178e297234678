"""Do the control rate, the physics step or the QP's set-up change the outcomes? Same tasks, several variants.

Runs the same right-hand grid on the same sampled situations with (a) the default configuration (500 Hz
control on 2 ms physics, the paper's controller rate), (b) 500 Hz control on 1 ms physics (2 substeps),
(c) 1 kHz control on 1 ms physics (inria_wbc's tests), (d) the QP with torque-limit rows (the default before
they became closed-loop only), (e) OSQP at 1e-5 tolerances and alpha 1.8 (session 2's settings), (f) OSQP at
a relative tolerance of 1e-4 (session 3's; 1e-3 now), (g) the torso orientation task off and (h) the left
arm's posture weight not raised (D-Reflex's values for both), and
reports, against (a), the share of episodes with the same status, the share that agree on reaching f_max,
and the mean |fitness difference|. Situations are prepared under each configuration (the pre-fault run
depends on it too).
Usage: python bench/control_rate.py [--situations 6] [--grid 4] [--seed 0] [--jobs 2] [--variants a,b,...]
"""

import argparse
import collections
import json
import multiprocessing

import numpy as np

from mtmb_ros.config import load_config
from mtmb_ros.experiment.situations import sample_situation
from mtmb_ros.procs import die_with_parent
from mtmb_ros.scenario.episode import Evaluator

VARIANTS = {
    '500Hz_2ms': {'simulation': {'timestep': 0.002, 'control_dt': 0.002}},
    '500Hz_1ms': {'simulation': {'timestep': 0.001, 'control_dt': 0.002}},
    '1kHz_1ms': {'simulation': {'timestep': 0.001, 'control_dt': 0.001}},
    'torque_rows': {'controller': {'torque_limits': True}},
    'osqp_1e-5': {'controller': {'qp_settings': {'eps_abs': 1e-5, 'eps_rel': 1e-5, 'alpha': 1.8}}},
    'osqp_rel_1e-4': {'controller': {'qp_settings': {'eps_rel': 1e-4}}},
    'torso_0': {'controller': {'torso_weight': 0.0}},              # D-Reflex's tasks.yaml: torso weight 0
    'left_arm_1': {'controller': {'left_arm_posture_scale': 1.0}},  # D-Reflex: one posture weight for all
}
REFERENCE = '500Hz_2ms'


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
    ap.add_argument('--variants', default=','.join(VARIANTS), help=f'comma-separated, among {list(VARIANTS)}')
    args = ap.parse_args(argv)
    variants = [REFERENCE] + [v for v in args.variants.split(',') if v and v != REFERENCE]
    unknown = sorted(set(variants) - set(VARIANTS))
    if unknown:
        ap.error(f'unknown variants {unknown}')
    jobs = [(v, i, args.seed, args.grid) for v in variants for i in range(args.situations)]
    res = {v: {} for v in variants}
    with multiprocessing.get_context('spawn').Pool(max(1, args.jobs), initializer=die_with_parent) as pool:
        for v, i, out in pool.imap_unordered(_run, jobs):
            res[v][i] = out
    ref = [e for i in sorted(res[REFERENCE]) for e in res[REFERENCE][i]]
    fmax = 10.0
    print(f'{args.situations} situations x {args.grid}x{args.grid} right-hand targets, seed {args.seed}')
    print(f'{"variant":11s} {"same status":>11s} {"same saved":>10s} {"|dfit| s":>8s} {"saved":>6s} {"wall s/ep":>9s}')
    for v in variants:
        eps = [e for i in sorted(res[v]) for e in res[v][i]]
        same = np.mean([a[0] == b[0] for a, b in zip(eps, ref)])
        same_saved = np.mean([(a[1] >= fmax) == (b[1] >= fmax) for a, b in zip(eps, ref)])
        dfit = np.mean([abs(a[1] - b[1]) for a, b in zip(eps, ref)])
        saved = sum(a[1] >= fmax for a in eps)
        wall = np.mean([a[2] for a in eps])
        hist = dict(collections.Counter(a[0] for a in eps).most_common())
        print(f'{v:11s} {100 * same:10.1f}% {100 * same_saved:9.1f}% {dfit:8.3f} {saved:6d} {wall:9.2f}  {hist}')
        print(json.dumps({'bench': 'control_rate', 'variant': v, 'same_status_pct': round(100 * same, 1),
                          'same_saved_pct': round(100 * same_saved, 1), 'mean_abs_fitness_diff': round(dfit, 3),
                          'saved': int(saved), 'episodes': len(eps), 'wall_s_per_episode': round(wall, 3),
                          'statuses': hist}))


if __name__ == '__main__':
    main()
