r"""The command box by reachability: random commands over an oversized box, and the box of the reached wall.

The paper sets the command ranges "to broadly represent reachable contact positions on the wall". This probe
draws situations as a comparison campaign does (rejected if a rule set of ``--rules`` rejects their pre-fault
run), runs ``--per-task`` seeded uniform commands over an oversized box on every task (right hand, both
hands), past every self-collision event, and keeps every hand's first wall contact, saved or not. Then the
rule of doc/reproduction.md ("The command box"): per axis, the ``--quantile`` and 1 - ``--quantile`` quantiles of
the reached points (both hands, both hand sets), moved out to the next cell edges (multiples of the cell size);
while fewer than ``--share`` of the points lie inside, the edge with the most points beyond it moves out by a
cell. Printed and written (``--out``/box.json): the box, the share of reached points inside the old box and
inside the new one, the solution rates inside and outside the old box and along Z, per hand set and rule set.

    .venv/bin/python bench/command_box.py --situations 20 --situation-seed 7 --per-task 40 --jobs 2 \
        --out results/command_box

Resumable: ``--out``/episodes.jsonl holds one line per episode; a run with the same arguments skips those.
"""

import argparse
import json
import math
import multiprocessing
import os
import time

import numpy as np

from mtmb_ros.config import config_from_dict, merge, raw_config
from mtmb_ros.studies.comparison import campaign

HAND_SETS = ('right', 'both')


def commands(situation, hands, n, box, seed):
    """Return ``n`` seeded uniform commands of a task over ``box`` ((x_lo, x_hi), (z_lo, z_hi))."""
    rng = np.random.default_rng(np.random.SeedSequence([int(seed), int(situation), HAND_SETS.index(hands)]))
    k = 1 if hands == 'right' else 2
    lo = np.array([box[0][0], box[1][0]] * k)
    hi = np.array([box[0][1], box[1][1]] * k)
    return [tuple(float(v) for v in lo + rng.random(2 * k) * (hi - lo)) for _ in range(n)]


def _episode(job):
    cfg, meta, rules, situation, hands, command = job
    from mtmb_ros.scenario.situation import situation_from_dict
    ev = campaign._evaluator(cfg, None)
    s = ev.prepared(situation_from_dict(meta[situation], ev.cfg.scenario))
    r = ev.evaluate(s, hands, command, all_rules=True)
    outcomes = r.to_dict()['outcomes']
    out = {rule: {k: outcomes[rule][k] for k in ('fitness', 'status', 'reached', 'cells')} for rule in rules}
    return {'situation': situation, 'hands': hands, 'command': list(command), 'outcomes': out,
            'wall_time': round(r.wall_time, 3)}


def _init():
    from mtmb_ros.procs import die_with_parent
    die_with_parent()


def edge_out(v, cell, up):
    """Return ``v`` moved out to the next multiple of ``cell`` (up or down); a multiple stays."""
    k = v / cell
    return cell * (math.ceil(k - 1e-9) if up else math.floor(k + 1e-9))


def choose_box(points, quantile, share, cell, limit):
    """Return the box ((x_lo, x_hi), (z_lo, z_hi)) of the rule and its share of ``points`` (N x 2)."""
    p = np.asarray(points, dtype=float)
    box = [[edge_out(float(np.quantile(p[:, a], quantile)), cell, False),
            edge_out(float(np.quantile(p[:, a], 1 - quantile)), cell, True)] for a in (0, 1)]

    def inside(b):
        return (p[:, 0] >= b[0][0]) & (p[:, 0] <= b[0][1]) & (p[:, 1] >= b[1][0]) & (p[:, 1] <= b[1][1])

    def check(b):
        if any(b[a][0] < limit[a][0] - 1e-9 or b[a][1] > limit[a][1] + 1e-9 for a in (0, 1)):
            raise RuntimeError(f'the box {b} leaves the oversized box {limit}: probe a larger one')

    check(box)
    while inside(box).mean() < share:
        beyond = {(a, s): int(((p[:, a] < box[a][0]) if s == 0 else (p[:, a] > box[a][1])).sum())
                  for a in (0, 1) for s in (0, 1)}
        a, s = max(beyond, key=beyond.get)
        box[a][s] += cell if s else -cell
        check(box)
    return tuple(tuple(round(v, 6) for v in b) for b in box), float(inside(box).mean())


def _in(box, x, z):
    return box[0][0] <= x <= box[0][1] and box[1][0] <= z <= box[1][1]


def rates(rows, rule, old, f_max, probe):
    """Return the solution rates of ``rule`` per hand set: inside / outside the old box, by Z tenth of the probe box."""
    out = {}
    for hands in HAND_SETS:
        rs = [r for r in rows if r['hands'] == hands]
        saved = [r['outcomes'][rule]['fitness'] >= f_max - 1e-9 and r['outcomes'][rule]['cells'] is not None
                 for r in rs]
        inside = [all(_in(old, r['command'][2 * i], r['command'][2 * i + 1]) for i in range(len(r['command']) // 2))
                  for r in rs]
        z = np.array([r['command'][1] for r in rs])
        tenth = np.minimum(9, ((z - probe[1][0]) / (probe[1][1] - probe[1][0]) * 10).astype(int))

        def rate(mask):
            m = np.asarray(mask, dtype=bool)
            return {'episodes': int(m.sum()), 'solutions': int(np.asarray(saved)[m].sum()),
                    'rate': round(float(np.asarray(saved)[m].mean()), 4) if m.any() else None}
        out[hands] = {'inside_old_box': rate(inside), 'outside_old_box': rate([not v for v in inside]),
                      'right_hand_z_tenths': [rate(tenth == k) for k in range(10)]}
    return out


def analyse(rows, args, old, cell, f_max):
    """Return the probe's result: the box of the rule and what it is measured against."""
    pts = [p for r in rows for p in r['outcomes'][args.rules[0]]['reached'].values()]
    probe = (tuple(args.probe_x), tuple(args.probe_z))
    box, share = choose_box(pts, args.quantile, args.share, cell, probe)
    p = np.asarray(pts)
    q = {f'{a}_{k}': round(float(np.quantile(p[:, i], v)), 4) for i, a in enumerate('xz')
         for k, v in (('q005', 0.005), ('q50', 0.5), ('q995', 0.995), ('min', 0.0), ('max', 1.0))}
    return {'bench': 'command_box', 'episodes': len(rows), 'reached_points': len(pts), 'rule': vars(args),
            'probe_box': probe, 'old_box': old, 'box': box, 'share_inside_box': round(share, 4),
            'share_inside_old_box': round(float(np.mean([_in(old, x, z) for x, z in pts])), 4),
            'reached_quantiles': q,
            'solution_rates': {rule: rates(rows, rule, old, f_max, probe) for rule in args.rules}}


def parse(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--config', default=None, help='the configuration (default: config/default.yaml)')
    ap.add_argument('--situations', type=int, default=20)
    ap.add_argument('--situation-seed', type=int, default=7)
    ap.add_argument('--per-task', type=int, default=40)
    ap.add_argument('--seed', type=int, default=0, help='seed of the commands')
    ap.add_argument('--probe-x', type=float, nargs=2, default=(-1.5, 1.5))
    ap.add_argument('--probe-z', type=float, nargs=2, default=(0.0, 2.2))
    ap.add_argument('--rules', nargs='+', default=['none', 'arm_spheres'])
    ap.add_argument('--quantile', type=float, default=0.005)
    ap.add_argument('--share', type=float, default=0.99)
    ap.add_argument('--jobs', type=int, default=2)
    ap.add_argument('--out', default='results/command_box')
    return ap.parse_args(argv)


def main(argv=None):
    args = parse(argv)
    base = raw_config(args.config)
    old = (tuple(base['scenario']['command_x']), tuple(base['scenario']['command_z']))
    raw = merge(base, {'experiment': {'situations': args.situations, 'situation_seed': args.situation_seed},
                       'scenario': {'command_x': list(args.probe_x), 'command_z': list(args.probe_z)},
                       'compare': {'rule_sets': list(args.rules)}})
    cfg = config_from_dict(raw)
    os.makedirs(args.out, exist_ok=True)
    log = os.path.join(args.out, 'episodes.jsonl')
    rows = [json.loads(line) for line in open(log)] if os.path.exists(log) else []
    done = {(r['situation'], r['hands'], tuple(r['command'])) for r in rows}
    t0 = time.time()
    with multiprocessing.get_context('spawn').Pool(args.jobs, initializer=_init) as pool:
        meta_path = os.path.join(args.out, 'situations.json')
        if os.path.exists(meta_path):
            meta = json.load(open(meta_path))
        else:
            meta = list(pool.imap(campaign.draw_situation, [(cfg, i) for i in range(args.situations)]))
            json.dump(meta, open(meta_path, 'w'), indent=1)
        box = (tuple(args.probe_x), tuple(args.probe_z))
        jobs = [(cfg, meta, args.rules, i, h, c) for i in range(args.situations) for h in HAND_SETS
                for c in commands(i, h, args.per_task, box, args.seed) if (i, h, c) not in done]
        print(f'command_box: {len(jobs)} episodes to run ({len(done)} done)', flush=True)
        with open(log, 'a') as f:
            for k, row in enumerate(pool.imap_unordered(_episode, jobs)):
                f.write(json.dumps(row) + '\n')
                f.flush()
                rows.append(row)
                if (k + 1) % 100 == 0:
                    print(f'{k + 1}/{len(jobs)} in {time.time() - t0:.0f} s', flush=True)
    result = analyse(rows, args, old, float(base['scenario']['cell_size']), float(base['scenario']['max_time']))
    result['wall_s_this_run'] = round(time.time() - t0, 1)
    json.dump(result, open(os.path.join(args.out, 'box.json'), 'w'), indent=1)
    print(json.dumps({k: result[k] for k in ('episodes', 'reached_points', 'box', 'share_inside_box',
                                             'share_inside_old_box')}))


if __name__ == '__main__':
    main()
