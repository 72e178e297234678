#!/usr/bin/env python3
"""Chaos: one experiment under ``mtmb up --workers 2 --separate`` while a seeded schedule SIGKILLs its nodes.

    .venv/bin/python bench/chaos.py --budget 600 --kills 12 --seed 0 --publish results/published/chaos
    .venv/bin/python bench/chaos.py --family analytic --budget 2000          # the same on analytic workers

It starts the optimizer and two workers (a sim node and a controller node each, separate processes) on a ROS
domain of its own (the domain coordinator's), starts one MTMB-MAP-Elites experiment, and kills, at seeded
moments spread over the run (the situations' preparation included), a seeded choice of: a sim node, a
controller node, a whole worker (both) or the optimizer. ``mtmb up`` restarts what died; the optimizer resumes
its experiment from its marker. Then it checks: evaluations == budget, every ask logged once (none lost, none
repeated), the log recounts to summary.json, and once ``mtmb up`` is stopped no node of the run is left. One
JSON line (schedule, figures, commit); ``--publish DIR`` writes it to DIR/chaos.json.
"""

import argparse
import json
import os
import re
import signal
import subprocess
import sys
import tempfile
import threading
import time

import numpy as np

from mtmb_ros import ros_env
from mtmb_ros.config import load_config
from mtmb_ros.experiment import results as res
from mtmb_ros.procs import die_with_parent
from mtmb_ros.studies.comparison import stats as comparison

TARGETS = ('sim_node', 'wbc_node', 'worker', 'optimizer_node')


def parse() -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    p.add_argument('--budget', type=int, default=600)
    p.add_argument('--situations', type=int, default=2)
    p.add_argument('--kills', type=int, default=12)
    p.add_argument('--seed', type=int, default=0, help='seed of the schedule (and of the experiment)')
    p.add_argument('--family', choices=('talos', 'analytic'), default='talos')
    p.add_argument('--expected-rate', type=float, default=None,
                   help='evaluations per second expected (default: 1.5 Talos, 60 analytic): spreads the kills')
    p.add_argument('--publish', default=None, metavar='DIR')
    return p.parse_args()


class Launch:
    """``mtmb up`` as a child: its output read in a thread, the current pid of every node."""

    def __init__(self, argv: list, env: dict) -> None:
        self.proc = subprocess.Popen(argv, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                                     start_new_session=True, preexec_fn=die_with_parent)
        self.lines: list = []
        self.pids: dict = {}
        self.all_pids: set = set()
        threading.Thread(target=self._read, daemon=True).start()

    def _read(self) -> None:
        assert self.proc.stdout is not None
        for line in self.proc.stdout:
            self.lines.append(line.rstrip('\n'))
            m = re.search(r'(?:started|restarted) (\S+) \(pid (\d+)', line)
            if m:
                self.pids[m.group(1)] = int(m.group(2))
                self.all_pids.add(int(m.group(2)))

    def wait_for(self, pattern: str, timeout: float) -> None:
        end = time.monotonic() + timeout
        while not any(re.search(pattern, x) for x in self.lines):
            if time.monotonic() > end or self.proc.poll() is not None:
                raise RuntimeError(f'{pattern!r} not seen: ' + '\n'.join(self.lines[-20:]))
            time.sleep(0.1)


def schedule(rng: np.random.Generator, kills: int, span: float) -> list:
    """Seeded (time, target, worker) kills spread over ``span`` s (the first during the preparation)."""
    times = np.sort(rng.uniform(0.0, span, kills))
    times[0] = min(times[0], 1.0)
    return [(float(t), str(rng.choice(TARGETS)), int(rng.integers(2))) for t in times]


def kill(launch: Launch, target: str, worker: int, family: str) -> list:
    """SIGKILL the target's process group(s); return the labels killed (an analytic worker is one process)."""
    names = ('sim_node', 'wbc_node') if target == 'worker' else (target,)
    labels = ['/optimizer_node'] if target == 'optimizer_node' else [
        f'/worker_{worker}/{n}' for n in (names if family == 'talos' else ('analytic_worker',))]
    done: list = []
    end = time.monotonic() + 20.0      # a target that is down (killed before, restarting) is killed once back
    while not done and time.monotonic() < end:
        for label in labels:
            pid = launch.pids.get(label)
            if pid is not None and alive(pid):
                try:
                    os.killpg(pid, signal.SIGKILL)
                    done.append(label)
                except ProcessLookupError:
                    pass
        if not done:
            time.sleep(0.2)
    return done


def alive(pid: int) -> bool:
    try:
        with open(f'/proc/{pid}/stat') as f:
            return f.read().split(')')[-1].split()[0] != 'Z'
    except OSError:
        return False


def launch_config(args: argparse.Namespace, tmp: str) -> str:
    """Write the launch configuration (the optimizer and two workers, restarted when killed); return its path."""
    nodes = [{'executable': 'optimizer_node', 'parameters': {'workers': ['/worker_0', '/worker_1']}}]
    if args.family == 'talos':
        nodes += [{'executable': n, 'per_worker': True} for n in ('sim_node', 'wbc_node')]
    else:
        nodes += [{'executable': 'analytic_worker', 'per_worker': True, 'parameters': {'delay': 0.01}}]
    cfg = {'launch': {'workers': 2, 'timeout': 120, 'restarts': 4 * args.kills, 'restart_delay': 0.5,
                      'nodes': nodes},
           'experiment': {'family': args.family, 'situations': args.situations,
                          'results_root': os.path.join(tmp, 'results')}}
    path = os.path.join(tmp, 'chaos.yaml')
    with open(path, 'w') as f:
        json.dump(cfg, f)
    return path


def run_with_kills(args: argparse.Namespace, launch: 'Launch', env: dict, folder: str, plan: list) -> list:
    """Start the experiment, kill the planned processes at their times, wait for it to finish; return the kills."""
    mtmb = os.path.join(os.path.dirname(sys.executable), 'mtmb')
    launch.wait_for(r'all \d+ node\(s\) are up', 180)
    subprocess.run([mtmb, 'experiment', 'start', '--algorithm', 'mtmb', '--budget', str(args.budget),
                    '--seed', str(args.seed), '--results-dir', folder], env=env, check=True,
                   capture_output=True, text=True, timeout=120)
    start, done_kills = time.time(), []
    for at, target, worker in plan:
        time.sleep(max(0.0, start + at - time.time()))
        done_kills.append({'t': round(time.time() - start, 2), 'target': target, 'worker': worker,
                           'killed': kill(launch, target, worker, args.family),
                           'evaluations': len(res.read_log(os.path.join(folder, res.LOG)))})
    end = time.time() + 30 * 60
    while not (os.path.exists(os.path.join(folder, 'summary.json'))
               and res.read_json(os.path.join(folder, 'summary.json')).get('state') == 'done'):
        if time.time() > end or launch.proc.poll() is not None:
            raise RuntimeError('the experiment did not finish: ' + '\n'.join(launch.lines[-20:]))
        time.sleep(0.5)
    return done_kills


def stop_launch(launch: 'Launch') -> None:
    """Stop ``mtmb up`` (SIGINT, then SIGKILL after 60 s)."""
    if launch.proc.poll() is None:
        os.killpg(launch.proc.pid, signal.SIGINT)
        try:
            launch.proc.wait(timeout=60)
        except subprocess.TimeoutExpired:
            os.killpg(launch.proc.pid, signal.SIGKILL)


def main() -> int:
    args = parse()
    import domain_coordinator
    rate = args.expected_rate or (1.5 if args.family == 'talos' else 60.0)
    tmp = tempfile.mkdtemp(prefix='mtmb-chaos-')
    folder = os.path.join(tmp, 'results', 'chaos')
    path = launch_config(args, tmp)
    rng = np.random.default_rng(args.seed)
    plan = schedule(rng, args.kills, 0.8 * args.budget / rate)
    mtmb = os.path.join(os.path.dirname(sys.executable), 'mtmb')
    with domain_coordinator.domain_id(selector=ros_env.test_domain_ids()) as domain:
        env = ros_env.child_env(domain_id=domain, force_domain=True)
        launch = Launch([mtmb, 'up', '--config', path, '--log-dir', os.path.join(tmp, 'logs')], env)
        t0 = time.time()
        try:
            done_kills = run_with_kills(args, launch, env, folder, plan)
            wall = time.time() - t0
        finally:
            stop_launch(launch)
        time.sleep(1.0)
        left = sorted(p for p in launch.all_pids if alive(p))
    rows = res.read_log(os.path.join(folder, res.LOG))
    summary = res.read_json(os.path.join(folder, 'summary.json'))
    again = comparison.recount(rows, int(summary['tasks']), load_config().scenario.max_time)
    asks = sorted(r['ask'] for r in rows)
    out = {'bench': 'chaos', 'family': args.family, 'budget': args.budget, 'seed': args.seed,
           'kills': done_kills, 'kills_done': sum(bool(k['killed']) for k in done_kills),
           'restarts': sum('restarted ' in x for x in launch.lines), 'evaluations': len(rows),
           'lost': len(set(range(args.budget)) - set(asks)), 'repeated': len(asks) - len(set(asks)),
           'recount_equal': (again['tasks_solved'] == summary['tasks_solved']
                             and again['solutions'] == summary['solutions'] and len(rows) == summary['evaluations']),
           'left_running': left, 'wall_s': round(wall, 1), 'commit': _commit()}
    line = json.dumps(out)
    print(line, flush=True)
    if args.publish:
        os.makedirs(args.publish, exist_ok=True)
        with open(os.path.join(args.publish, 'chaos.json'), 'w') as f:
            f.write(line + '\n')
    ok = out['evaluations'] == args.budget and not out['lost'] and not out['repeated'] and out['recount_equal'] \
        and not left
    return 0 if ok else 1


def _commit() -> str:
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    return subprocess.run(['git', '-C', root, 'rev-parse', 'HEAD'], capture_output=True, text=True).stdout.strip()


if __name__ == '__main__':
    sys.exit(main())
