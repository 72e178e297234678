"""The physics part of ``mtmb demo``: a few real Talos episodes in-process, printed and logged as JSON lines.

Until the optimizer node exists, this is the demo's "small experiment": it samples situations, evaluates a
handful of wall contacts on each (right hand and both hands) and writes ``results/demo/episodes.jsonl``.
"""

import json
import os
import time


def run(out, situations=3, seed=0, results_dir='results/demo'):
    """Sample ``situations`` situations, evaluate a few commands on each, print a table; return the rows."""
    from mtmb_ros.scenario.episode import Evaluator
    from mtmb_ros.scenario.situation import sample_situation
    ev = Evaluator()
    commands = [('right', (0.0, 1.0)), ('right', (0.75, 0.75)), ('right', (-0.5, 1.4)),
                ('both', (0.3, 1.0, 0.6, 1.2))]
    os.makedirs(results_dir, exist_ok=True)
    path = os.path.join(results_dir, 'episodes.jsonl')
    rows = []
    print(f'\nTalos episodes in-process ({situations} situations, seed {seed}; f_max '
          f'{ev.cfg.scenario.max_time:g} s)', file=out, flush=True)
    print(f'{"sit":>3s}  {"hands":5s}  {"command":22s}  {"status":22s}  {"fitness":>7s}  {"cells":10s}  '
          f'{"wall s":>6s}', file=out)
    with open(path, 'w') as log:
        for i in range(situations):
            t0 = time.perf_counter()
            s = sample_situation(i, seed, ev)
            print(f'situation {i}: {s.faults}; wall {s.wall.distance:.2f} m, {s.wall.angle:+.2f} rad '
                  f'({s.draws} draw(s), {time.perf_counter() - t0:.1f} s to prepare)', file=out, flush=True)
            for hands, cmd in commands:
                r = ev.evaluate(s, hands, cmd)
                row = dict(r.to_dict(), situation=s.describe())
                log.write(json.dumps(row) + '\n')
                rows.append(row)
                cells = '-' if r.cells is None else ','.join(map(str, r.cells))
                print(f'{i:3d}  {hands:5s}  {",".join(f"{c:+.2f}" for c in cmd):22s}  {r.status:22s}  '
                      f'{r.fitness:7.3f}  {cells:10s}  {r.wall_time:6.2f}', file=out, flush=True)
    print(f'episodes written to {path}', file=out, flush=True)
    return rows
