"""Where an episode's time goes: cProfile's top functions over bench/episode_cost.py's episodes, in-process.

Runs the first ``--episodes`` of episode_cost's seeded episodes (``studies/speed/episodes.py``: the
comparison's situations, right-hand and both-hands commands alternately) once unprofiled, for the split of a
control step into the controller's parts (Pinocchio, QP build, QP solve: its own timers), the physics and the
rest of the loop, then once under cProfile, and prints the split and the top functions by their own time
(cProfile slows small calls: read it for ranks). With OSQP it also prints how the solves spread over ADMM
iteration counts: the share of solves and of the solver's time in each bracket.
On a loaded machine, ``--clock cpu`` times the parts in the thread's CPU time (each reading costs a system call,
under a microsecond, that the parts then include); the default ``wall`` is ``time.perf_counter``.
Usage: python bench/episode_profile.py [--episodes 20] [--top 25] [--set JSON] [--clock wall|cpu]
"""

import argparse
import cProfile
import io
import json
import os
import pstats
import sys
import time

import numpy as np

from mtmb_ros.config import load_config
from mtmb_ros.control.qp import OsqpSolver
from mtmb_ros.experiment.situations import sample_situation
from mtmb_ros.scenario.episode import Evaluator
from mtmb_ros.sim.simulator import Simulator
from mtmb_ros.studies.speed.episodes import seeded_episodes


def run(ev, sits, todo):
    steps = 0
    for j in todo:
        r = ev.evaluate(sits[j['situation']], j['hands'], j['command'])
        steps += int(round((r.fitness - sits[j['situation']].fault_time) / ev.cfg.sim.control_dt))
    return steps


BRACKETS = (0, 25, 100, 400, 1000)     # ADMM iterations (a bracket runs to the next one)


def iteration_spread(solves):
    """Return the brackets of ``solves`` ((iterations, seconds) pairs): share of solves and of their time."""
    it, dt = np.array([s[0] for s in solves]), np.array([s[1] for s in solves])
    rows = []
    for lo, hi in zip(BRACKETS, BRACKETS[1:] + (None,)):
        m = (it >= lo) if hi is None else (it >= lo) & (it < hi)
        rows.append({'from': lo, 'to': hi, 'solves_pct': round(100 * float(m.mean()), 2),
                     'time_pct': round(100 * float(dt[m].sum() / dt.sum()), 1)})
    return {'solves': len(it), 'median': float(np.median(it)), 'mean': round(float(it.mean()), 1),
            'us_per_iteration': round(1e6 * float(dt.sum() / max(1, it.sum())), 2), 'brackets': rows}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--episodes', type=int, default=20)
    ap.add_argument('--top', type=int, default=25)
    ap.add_argument('--set', default='{}', help='config overrides (JSON sections)')
    ap.add_argument('--clock', choices=('wall', 'cpu'), default='wall', help="the parts' clock (cpu: thread time)")
    args = ap.parse_args(argv)
    clock = time.thread_time if args.clock == 'cpu' else time.perf_counter
    ev = Evaluator(load_config(overrides=json.loads(args.set)))
    ev.ctl.clock = clock
    sits = [sample_situation(i, 0, ev) for i in range(6)]
    todo = seeded_episodes(args.episodes, 6, 0)
    physics = [0.0]
    step = Simulator.step

    def timed_step(sim):
        t0 = clock()
        step(sim)
        physics[0] += clock() - t0

    Simulator.step = timed_step
    solves, run_qp = [], OsqpSolver._run

    def counted_run(solver):
        t0 = clock()
        out = run_qp(solver)
        solves.append((solver._prob._solver.info.iter, clock() - t0))
        return out

    OsqpSolver._run = counted_run
    ev.ctl.profile, ev.ctl.timing[:] = True, 0.0
    c0 = time.process_time()
    steps = run(ev, sits, todo)
    cpu = time.process_time() - c0
    Simulator.step = step
    OsqpSolver._run = run_qp
    ev.ctl.profile = False
    pin_, build, solve = ev.ctl.timing / steps * 1e6
    total, phys = cpu / steps * 1e6, physics[0] / steps * 1e6
    split = {'us_per_step': round(total, 1), 'pinocchio_us': round(pin_, 1), 'qp_build_us': round(build, 1),
             'qp_solve_us': round(solve, 1), 'physics_us': round(phys, 1),
             'rest_us': round(total - pin_ - build - solve - phys, 1)}
    print(f'{len(todo)} episodes, {steps} control steps: ' + ', '.join(f'{k} {v}' for k, v in split.items()))
    spread = iteration_spread(solves) if solves else None
    if spread:
        print(f"OSQP: {spread['solves']} solves, iterations median {spread['median']:g} mean {spread['mean']}, "
              f"{spread['us_per_iteration']} us per iteration")
        for b in spread['brackets']:
            span = f"{b['from']}-{b['to']}" if b['to'] else f">= {b['from']}"
            print(f"  {span:>10} iterations: {b['solves_pct']:6.2f}% of solves, {b['time_pct']:5.1f}% of the time")
    prof = cProfile.Profile()
    prof.enable()
    run(ev, sits, todo)
    prof.disable()
    out = io.StringIO()
    pstats.Stats(prof, stream=out).sort_stats('tottime').print_stats(args.top)
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__))) + os.sep
    sys.stdout.write(out.getvalue().replace(root, ''))
    print(json.dumps({'bench': 'episode_profile', 'episodes': len(todo), 'steps': steps, **split,
                      'osqp_iterations': spread, 'set': json.loads(args.set), 'clock': args.clock}))


if __name__ == '__main__':
    main()
