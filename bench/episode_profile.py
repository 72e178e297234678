"""Where an episode's time goes: cProfile's top functions over bench/episode_cost.py's episodes, in-process.

Runs the first ``--episodes`` of episode_cost's seeded episodes (``experiment/bench_episodes.py``: the
comparison's situations, right-hand and both-hands commands alternately) once unprofiled, for the split of a
control step into the controller's parts (Pinocchio, QP build, QP solve: its own timers), the physics and the
rest of the loop, then once under cProfile, and prints the split and the top functions by their own time
(cProfile slows small calls: read it for ranks).
Usage: python bench/episode_profile.py [--episodes 20] [--top 25] [--set JSON]
"""

import argparse
import cProfile
import io
import json
import os
import pstats
import sys
import time

from mtmb_ros.config import load_config
from mtmb_ros.experiment.bench_episodes import seeded_episodes
from mtmb_ros.experiment.situations import sample_situation
from mtmb_ros.scenario.episode import Evaluator
from mtmb_ros.sim.simulator import Simulator


def run(ev, sits, todo):
    steps = 0
    for j in todo:
        r = ev.evaluate(sits[j['situation']], j['hands'], j['command'])
        steps += int(round((r.fitness - sits[j['situation']].fault_time) / ev.cfg.sim.control_dt))
    return steps


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--episodes', type=int, default=20)
    ap.add_argument('--top', type=int, default=25)
    ap.add_argument('--set', default='{}', help='config overrides (JSON sections)')
    args = ap.parse_args(argv)
    ev = Evaluator(load_config(overrides=json.loads(args.set)))
    sits = [sample_situation(i, 0, ev) for i in range(6)]
    todo = seeded_episodes(args.episodes, 6, 0)
    physics = [0.0]
    step = Simulator.step

    def timed_step(sim):
        t0 = time.perf_counter()
        step(sim)
        physics[0] += time.perf_counter() - t0

    Simulator.step = timed_step
    ev.ctl.profile, ev.ctl.timing[:] = True, 0.0
    c0 = time.process_time()
    steps = run(ev, sits, todo)
    cpu = time.process_time() - c0
    Simulator.step = step
    ev.ctl.profile = False
    pin_, build, solve = ev.ctl.timing / steps * 1e6
    total, phys = cpu / steps * 1e6, physics[0] / steps * 1e6
    split = {'us_per_step': round(total, 1), 'pinocchio_us': round(pin_, 1), 'qp_build_us': round(build, 1),
             'qp_solve_us': round(solve, 1), 'physics_us': round(phys, 1),
             'rest_us': round(total - pin_ - build - solve - phys, 1)}
    print(f'{len(todo)} episodes, {steps} control steps: ' + ', '.join(f'{k} {v}' for k, v in split.items()))
    prof = cProfile.Profile()
    prof.enable()
    run(ev, sits, todo)
    prof.disable()
    out = io.StringIO()
    pstats.Stats(prof, stream=out).sort_stats('tottime').print_stats(args.top)
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__))) + os.sep
    sys.stdout.write(out.getvalue().replace(root, ''))
    print(json.dumps({'bench': 'episode_profile', 'episodes': len(todo), 'steps': steps, **split,
                      'set': json.loads(args.set)}))


if __name__ == '__main__':
    main()
