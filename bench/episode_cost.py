"""Episodes per core-second of today's tree against a reference commit, on the same episodes, in one run.

The reference commit's ``mtmb_ros`` (exported with ``git archive``) and today's each run in a worker process
(bench/episode_worker.py) on the comparison's situations (seed 0) and a fixed seeded set of random right-hand
and both-hands commands; batches alternate between the two, so that machine load hits both alike. Each
episode's cost is the worker's process CPU time (every thread counted). Prints one JSON line: episodes per
core-second of each side, their ratio, the share of episodes whose outcome (saved or not, and the status) is
the same, the share with the same behaviour cell(s), and the mean absolute fitness difference.
``--same-physics`` runs the reference under today's simulation settings: every key of today's ``simulation``
section whose value the reference's config/default.yaml does not have is set on the reference side; a key the
reference does not know is an error unless today's value is its NEUTRAL one (mtmb_ros/config.py), the behaviour
from before the key existed. ``--reference-set`` is applied on top.
Usage: python bench/episode_cost.py [--reference c98cd11] [--episodes 200] [--situations 6] [--batch 10]
       [--set JSON] [--reference-set JSON] [--same-physics] [--out FILE]
"""

import argparse
import json
import os
import subprocess
import sys
import tempfile

import numpy as np
import yaml

from mtmb_ros.config import merge, NEUTRAL, raw_config
from mtmb_ros.studies.speed.episodes import seeded_episodes

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)


def export(commit, dest):
    """Write the tree of ``commit`` (mtmb_ros/ and config/) into ``dest``; return its commit hash."""
    full = subprocess.run(['git', '-C', ROOT, 'rev-parse', commit], check=True, capture_output=True,
                          text=True).stdout.strip()
    tar = subprocess.run(['git', '-C', ROOT, 'archive', full, 'mtmb_ros', 'config'], check=True,
                         capture_output=True).stdout
    subprocess.run(['tar', '-x', '-C', dest], input=tar, check=True)
    return full


def same_physics(today, reference, neutral=None):
    """Return the ``simulation`` overrides that give the reference (its default section) today's physics.

    ``today`` and ``reference`` are ``simulation`` sections; ``neutral`` maps a key added later to the value
    that behaves as before it (mtmb_ros/config.py NEUTRAL). Raises ``ValueError`` on a key the reference
    does not know whose value today is not the neutral one: the reference cannot run that physics.
    """
    neutral = {k: v for (sec, k), v in (NEUTRAL if neutral is None else neutral).items() if sec == 'simulation'}
    out, missing = {}, []
    for key, value in today.items():
        if key not in reference:
            if key not in neutral or neutral[key] != value:
                missing.append(f'{key}: {value!r}')
        elif reference[key] != value:
            out[key] = value
    if missing:
        raise ValueError('the reference cannot run today\'s physics: its simulation section has no '
                         + ', '.join(missing))
    return out


def reference_overrides(tree, today_set, reference_set, same):
    """Return the reference side's overrides: today's physics (with ``same``), then ``reference_set``."""
    if not same:
        return reference_set
    with open(os.path.join(tree, 'config', 'default.yaml'), encoding='utf-8') as f:
        ref_sim = (yaml.safe_load(f) or {}).get('simulation') or {}
    sim = same_physics(raw_config(None, today_set)['simulation'], ref_sim)
    return merge({'simulation': sim} if sim else {}, reference_set)


class Side:
    """A worker process on one source tree."""

    def __init__(self, name, tree, situations, seed, overrides):
        env = dict(os.environ, PYTHONPATH=tree)
        self.name = name
        self.proc = subprocess.Popen([sys.executable, os.path.join(HERE, 'episode_worker.py'), '--situations',
                                      str(situations), '--seed', str(seed), '--set', overrides], env=env,
                                     stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
        ready = json.loads(self.proc.stdout.readline())
        if os.path.realpath(ready['ready']) != os.path.realpath(tree):
            raise RuntimeError(f'{name}: mtmb_ros came from {ready["ready"]}, not {tree}')
        self.results = []

    def run(self, jobs):
        for j in jobs:
            self.proc.stdin.write(json.dumps(j) + '\n')
        self.proc.stdin.flush()
        self.results += [json.loads(self.proc.stdout.readline()) for _ in jobs]

    def close(self):
        self.proc.stdin.close()
        self.proc.wait(timeout=60)


def compare(ref, new, f_max):
    """Return the figures of the two sides' results on the same episodes."""
    saved = [(a['fitness'] >= f_max, b['fitness'] >= f_max) for a, b in zip(ref, new)]
    same = [sa == sb and a['status'] == b['status'] for (sa, sb), a, b in zip(saved, ref, new)]
    cpu_ref, cpu_new = sum(r['cpu'] for r in ref), sum(r['cpu'] for r in new)
    steps = sum(r['steps'] for r in ref)
    return {
        'episodes': len(ref),
        'episodes_per_core_s_reference': round(len(ref) / cpu_ref, 3),
        'episodes_per_core_s': round(len(new) / cpu_new, 3),
        'ratio': round(cpu_ref / cpu_new, 3),
        'us_per_step_reference': round(cpu_ref / steps * 1e6, 1),
        'us_per_step': round(cpu_new / sum(r['steps'] for r in new) * 1e6, 1),
        'batch_ratio_median': None,
        'outcome_same': round(float(np.mean(same)), 4),
        'saved_same': round(float(np.mean([sa == sb for sa, sb in saved])), 4),
        'cells_same': round(float(np.mean([a['cells'] == b['cells'] for a, b in zip(ref, new)])), 4),
        'fitness_mad': round(float(np.mean([abs(a['fitness'] - b['fitness']) for a, b in zip(ref, new)])), 4),
        'saved_reference': sum(s for s, _ in saved), 'saved': sum(s for _, s in saved),
    }


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--reference', default='c98cd11', help='commit whose mtmb_ros is the reference')
    ap.add_argument('--episodes', type=int, default=200)
    ap.add_argument('--situations', type=int, default=6, help='situations 0..N-1 of --situation-seed')
    ap.add_argument('--situation-seed', type=int, default=0)
    ap.add_argument('--seed', type=int, default=0, help='seed of the commands')
    ap.add_argument('--batch', type=int, default=10, help='episodes per turn of each side')
    ap.add_argument('--set', default='{}', help="today's config overrides (JSON sections)")
    ap.add_argument('--reference-set', default='{}', help="the reference's config overrides (JSON sections)")
    ap.add_argument('--same-physics', action='store_true', help="the reference runs under today's simulation "
                    'settings (then --reference-set)')
    ap.add_argument('--out', help='also write the JSON line (and the per-episode results) to this file')
    args = ap.parse_args(argv)
    jobs = seeded_episodes(args.episodes, args.situations, args.seed)
    with tempfile.TemporaryDirectory(prefix='mtmb-ref-') as tree:
        ref_commit = export(args.reference, tree)
        ref_set = reference_overrides(tree, json.loads(args.set), json.loads(args.reference_set), args.same_physics)
        sides = [Side('reference', tree, args.situations, args.situation_seed, json.dumps(ref_set)),
                 Side('today', ROOT, args.situations, args.situation_seed, args.set)]
        batch_ratios = []
        for b in range(0, len(jobs), args.batch):
            chunk = jobs[b:b + args.batch]
            for s in (sides if (b // args.batch) % 2 == 0 else sides[::-1]):     # alternate who goes first
                s.run(chunk)
            cpu = [sum(r['cpu'] for r in s.results[b:]) for s in sides]
            batch_ratios.append(cpu[0] / cpu[1])
            print(f'{b + len(chunk)}/{len(jobs)} episodes: ratio {batch_ratios[-1]:.2f}', file=sys.stderr,
                  flush=True)
        for s in sides:
            s.close()
    ref, new = sides[0].results, sides[1].results
    out = compare(ref, new, 10.0)
    out['batch_ratio_median'] = round(float(np.median(batch_ratios)), 3)
    head = subprocess.run(['git', '-C', ROOT, 'rev-parse', 'HEAD'], capture_output=True, text=True).stdout.strip()
    dirty = bool(subprocess.run(['git', '-C', ROOT, 'status', '--porcelain', 'mtmb_ros', 'config'],
                                capture_output=True, text=True).stdout.strip())
    out = {'bench': 'episode_cost', **out, 'reference': ref_commit, 'commit': head, 'dirty': dirty,
           'situations': args.situations, 'situation_seed': args.situation_seed, 'seed': args.seed,
           'set': json.loads(args.set), 'reference_set': ref_set, 'same_physics': args.same_physics}
    print(json.dumps(out))
    if args.out:
        with open(args.out, 'w') as f:
            json.dump({**out, 'jobs': jobs, 'reference_results': ref, 'results': new}, f, indent=1)


if __name__ == '__main__':
    main()
