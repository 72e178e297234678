"""Re-run a sample of a stability check's episodes under configuration variants, side by side in one run.

Reads the episodes of a stability file (bench/reproduce.py's ``stability.json``: situation, hands, command and
the fitness under the long timeout), takes a seeded sample of N unstable ones (saved at f_max, fallen before
the timeout) and N stable ones, and re-runs each under the base configuration and under every ``--variant``
(JSON overrides on top of it), with the file's timeout, episode by episode in turn. Prints, per variant and
stratum: the episodes still saved at f_max, those stable to the timeout, the median slide of the hands on the
wall from their first touch to the episode's end (saved episodes), and the CPU cost per simulated second
against the base. One JSON line per variant.
Usage: python bench/stability_rerun.py --stability FILE [--config FILE] [--situation-seed 0]
       [--per-stratum 25] [--seed 0] [--variant NAME=JSON ...] [--out FILE]
"""

import argparse
import json
import time

import numpy as np

from mtmb_ros.config import load_config
from mtmb_ros.experiment.situations import sample_situation
from mtmb_ros.scenario.episode import Evaluator


def sample(episodes, f_max, t_long, n, seed):
    """Return ``{'unstable': [...], 'stable': [...]}``: up to ``n`` seeded episodes of each stratum."""
    rng = np.random.default_rng(seed)
    strata = {'unstable': [e for e in episodes if f_max <= e['fitness'] < t_long],
              'stable': [e for e in episodes if e['fitness'] >= t_long]}
    return {k: [v[i] for i in sorted(rng.choice(len(v), min(n, len(v)), replace=False))] for k, v in strata.items()}


class Variant:
    """One configuration: its evaluator, its situations, and the records of its episodes."""

    def __init__(self, name, path, overrides, situation_seed):
        self.name, self.overrides = name, overrides
        self.ev = Evaluator(load_config(path, overrides))
        self.seed = situation_seed
        self.situations = {}
        self.rows = []

    def run(self, stratum, e, t_long):
        ev = self.ev
        if e['situation'] not in self.situations:
            self.situations[e['situation']] = sample_situation(e['situation'], self.seed, ev)
        sit = self.situations[e['situation']]
        first, last = {}, {}

        def on_step(side):
            for h in ('right', 'left'):
                if ev.ctl.in_contact(h):
                    last[h] = side.sim.hand_position(h)
                    first.setdefault(h, last[h])

        c0 = time.process_time()
        r = ev.evaluate(sit, e['hands'], e['command'], max_time=t_long, on_step=on_step)
        cpu = time.process_time() - c0
        slide = max((float(np.linalg.norm(last[h] - first[h])) for h in first), default=0.0)
        self.rows.append({'stratum': stratum, 'situation': e['situation'], 'hands': e['hands'],
                          'command': list(e['command']), 'published_fitness': e['fitness'],
                          'fitness': round(float(r.fitness), 3), 'status': r.status, 'slide_m': round(slide, 4),
                          'cpu_s': round(cpu, 3), 'simulated_s': round(float(r.fitness) - sit.fault_time, 3)})


def summary(v, base, f_max, t_long):
    """Return the JSON line of variant ``v`` (``base``: the base variant, for the cost ratio)."""
    out = {'bench': 'stability_rerun', 'variant': v.name, 'set': v.overrides, 'f_max': f_max, 'timeout': t_long}
    for stratum in ('unstable', 'stable'):
        rows = [r for r in v.rows if r['stratum'] == stratum]
        saved = [r for r in rows if r['fitness'] >= f_max]
        out[stratum] = {'episodes': len(rows), 'saved_at_f_max': len(saved),
                        'stable_to_timeout': sum(r['fitness'] >= t_long for r in rows),
                        'median_slide_m': round(float(np.median([r['slide_m'] for r in saved])), 3) if saved else None}
    cost = sum(r['cpu_s'] for r in v.rows) / max(1e-9, sum(r['simulated_s'] for r in v.rows))
    base_cost = sum(r['cpu_s'] for r in base.rows) / max(1e-9, sum(r['simulated_s'] for r in base.rows))
    out['cpu_per_simulated_s'] = round(cost, 4)
    out['cost_ratio'] = round(cost / base_cost, 3)
    return out


def parse_variant(text):
    name, _, js = text.partition('=')
    if not name or not js:
        raise argparse.ArgumentTypeError(f'--variant takes NAME=JSON, got {text!r}')
    return name, json.loads(js)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--stability', required=True, help="a stability file (bench/reproduce.py's stability.json)")
    ap.add_argument('--config', default=None, help='the configuration its episodes ran under')
    ap.add_argument('--situation-seed', type=int, default=0)
    ap.add_argument('--per-stratum', type=int, default=25)
    ap.add_argument('--seed', type=int, default=0)
    ap.add_argument('--variant', type=parse_variant, action='append', default=[])
    ap.add_argument('--out', default=None, help='also write the JSON lines and every episode here')
    args = ap.parse_args(argv)
    data = json.load(open(args.stability))
    t_long = float(data['stability_time'])
    variants = [Variant('base', args.config, None, args.situation_seed)]
    variants += [Variant(n, args.config, o, args.situation_seed) for n, o in args.variant]
    f_max = float(variants[0].ev.cfg.scenario.max_time)
    picked = sample(data['episodes'], f_max, t_long, args.per_stratum, args.seed)
    for stratum, eps in picked.items():
        for k, e in enumerate(eps):
            for v in variants:        # in turn, so that machine load hits every variant alike
                v.run(stratum, e, t_long)
            print(f'{stratum} {k + 1}/{len(eps)}: ' + ', '.join(
                f"{v.name} {v.rows[-1]['fitness']:.2f} {v.rows[-1]['status']}" for v in variants), flush=True)
    lines = [summary(v, variants[0], f_max, t_long) for v in variants]
    for line in lines:
        print(json.dumps(line))
    if args.out:
        with open(args.out, 'w') as f:
            json.dump({'stability': args.stability, 'config': args.config, 'seed': args.seed, 'summary': lines,
                       'episodes': {v.name: v.rows for v in variants}}, f, indent=1)


if __name__ == '__main__':
    main()
