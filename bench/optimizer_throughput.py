#!/usr/bin/env python3
"""How many evaluations per second one optimizer node dispatches and records, against the number of workers.

    .venv/bin/python bench/optimizer_throughput.py --publish results/published/scale
    .venv/bin/python bench/optimizer_throughput.py --workers 1,32 --repeats 1 --budget 3000 --seeds '' --no-profile

Analytic workers (``analytic_worker``, a zero-cost episode: microseconds, no delay) serve the real
``run_episode`` / ``episode_result`` protocol; ``--per-process`` of them share one process (one executor), so
that 32 workers are 4 processes. One ``optimizer_node`` per worker count, restricted to the first N worker
namespaces, runs MTMB-MAP-Elites experiments on the analytic family (``--situations`` situations, both hand
sets, ``--budget`` evaluations: archives of thousands of elites). Figures per run: evaluations per second over
the run's last 90% (the log's ``time`` field; the first 10% are the start), the optimizer's CPU seconds per
evaluation (/proc: its user + system time over the run), the elites at the end, and the machine's load
(``os.getloadavg``) before and after. Medians over ``--repeats``.

``--profile`` runs the optimizer of the largest worker count once more under cProfile and writes the top
functions (``profile.txt``). ``--seeds`` runs the comparison of 1 worker against the largest count: the same
experiments (``--compare-situations`` situations x 125 evaluations a task) with each seed, the metrics of
both, and exact two-sided Mann-Whitney tests (``mtmb_ros.studies.comparison.stats``). ``--publish DIR`` writes
``throughput.json`` (every run), ``comparison.json`` and ``profile.txt`` there.
"""

import argparse
import json
import os
import re
import shutil
import signal
import statistics
import subprocess
import sys
import tempfile
import time

from mtmb_ros import ros_env
from mtmb_ros.config import load_config
from mtmb_ros.experiment import results as res
from mtmb_ros.procs import die_with_parent
from mtmb_ros.studies.comparison import stats as comparison
from mtmb_ros.studies.speed.one_against_n import collect, compare, publish_line
HZ = os.sysconf('SC_CLK_TCK')

WORKER_HOST = '''
import functools, sys
from mtmb_ros.nodes import spinning
from mtmb_ros.nodes.analytic_worker import AnalyticWorker
spinning.run([functools.partial(AnalyticWorker, namespace=ns) for ns in sys.argv[1:]])
'''


def parse() -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    p.add_argument('--workers', default='1,4,16,32,64', help='worker counts, comma-separated')
    p.add_argument('--repeats', type=int, default=3)
    p.add_argument('--budget', type=int, default=6000)
    p.add_argument('--situations', type=int, default=50)
    p.add_argument('--per-process', type=int, default=8, help='analytic workers per process')
    p.add_argument('--profile', action=argparse.BooleanOptionalAction, default=True,
                   help='profile the optimizer at the largest worker count (default: on)')
    p.add_argument('--seeds', default='1,2,3,4,5', help='seeds of the 1-worker / N-worker comparison ("" skips)')
    p.add_argument('--compare-situations', type=int, default=20)
    p.add_argument('--reference', default='', metavar='COMMIT',
                   help="also run the optimizer of COMMIT's code, alternating with this tree's (before / after)")
    p.add_argument('--publish', default=None, metavar='DIR')
    return p.parse_args()


def popen(argv: list, env: dict, log: str) -> subprocess.Popen:
    with open(log, 'ab') as f:
        return subprocess.Popen(argv, env=env, stdin=subprocess.DEVNULL, stdout=f, stderr=subprocess.STDOUT,
                                start_new_session=True, preexec_fn=die_with_parent)


def stop(procs: list) -> None:
    for sig, wait in ((signal.SIGINT, 15.0), (signal.SIGKILL, 3.0)):
        for p in procs:
            if p.poll() is None:
                try:
                    os.killpg(p.pid, sig)
                except ProcessLookupError:
                    pass
        end = time.monotonic() + wait
        while time.monotonic() < end and any(p.poll() is None for p in procs):
            time.sleep(0.05)
    for p in procs:
        p.wait(timeout=5)


def cpu_seconds(pid: int) -> float:
    with open(f'/proc/{pid}/stat') as f:
        fields = f.read().rsplit(')', 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / HZ


class LineCounter:
    """The lines of a growing file, read incrementally."""

    def __init__(self, path: str) -> None:
        self.path, self.offset, self.lines = path, 0, 0

    def __call__(self) -> int:
        try:
            with open(self.path, 'rb') as f:
                f.seek(self.offset)
                chunk = f.read()
        except OSError:
            return self.lines
        self.offset += len(chunk)
        self.lines += chunk.count(b'\n')
        return self.lines


def cpu_per_evaluation(samples: list, total: int) -> float:
    """Return the optimizer's CPU ms per evaluation between 10% and 90% of the log (the steady state)."""
    inside = [(n, c) for n, c in samples if 0.1 * total <= n <= 0.9 * total]
    if len(inside) < 2 or inside[-1][0] == inside[0][0]:
        return None
    return round(1000 * (inside[-1][1] - inside[0][1]) / (inside[-1][0] - inside[0][0]), 3)


def optimizer_argv(names: list, root: str, profile: str = '') -> list:
    """Return the optimizer's command line (under cProfile, writing ``profile``, when given)."""
    ros = ['--ros-args', '-p', f'results_root:={root}', '-p', f"workers:=[{','.join(repr(n) for n in names)}]"]
    if not profile:
        code = ('import sys; sys.argv[0] = "optimizer_node"; '
                'from mtmb_ros.nodes.optimizer_node import main; sys.exit(main())')
        return [sys.executable, '-c', code] + ros
    code = ('import cProfile, sys; sys.argv[0] = "optimizer_node"; '
            'from mtmb_ros.nodes.optimizer_node import main; '
            f'cProfile.run("main()", {profile!r})')
    return [sys.executable, '-c', code] + ros


class Bench:
    """Worker processes up for the whole bench; one optimizer per worker count."""

    def __init__(self, args: argparse.Namespace, env: dict, tmp: str) -> None:
        self.args, self.env, self.tmp = args, env, tmp
        self.mtmb = os.path.join(os.path.dirname(sys.executable), 'mtmb')
        self.logs = os.path.join(tmp, 'logs')
        os.makedirs(self.logs, exist_ok=True)
        self.workers: list = []
        self.names: list = []
        self.k = 0

    def start_workers(self, n: int) -> None:
        self.names = [f'/worker_{i}' for i in range(n)]
        k = self.args.per_process
        for j in range(0, n, k):
            self.workers.append(popen([sys.executable, '-c', WORKER_HOST, *self.names[j:j + k]], self.env,
                                      os.path.join(self.logs, f'workers_{j}.log')))

    def run(self, n: int, specs: list, profile: str = '', code: str = '') -> list:
        """Run experiments ``specs`` [(seed, situations, budget)], each on a new optimizer with the first n workers.

        ``code``: a source tree whose optimizer runs (its PYTHONPATH), instead of this one's. The optimizer is
        stopped (SIGINT) once its log is complete: the figures come from the log, and the end's plots (one per
        situation, minutes on a loaded machine) are not waited for.
        """
        env = dict(self.env, PYTHONPATH=code) if code else self.env
        out = []
        for seed, situations, budget in specs:
            self.k += 1
            root = os.path.join(self.tmp, f'results-{self.k}')      # its own: a killed run resumes nowhere
            opt = popen(optimizer_argv(self.names[:n], root, profile), env,
                        os.path.join(self.logs, f'optimizer_{n}.log'))
            try:
                self.wait_workers(n)
                out.append(self.experiment(opt, n, seed, situations, budget, root))
            finally:
                stop([opt])
            shutil.rmtree(root, ignore_errors=True)
        return out

    def wait_workers(self, n: int, timeout: float = 300.0) -> None:
        end = time.monotonic() + timeout
        while True:
            r = subprocess.run([self.mtmb, 'experiment', 'status', '--timeout', '60'], env=self.env,
                               capture_output=True, text=True, timeout=120)
            seen = re.search(r'workers: (\d+)', r.stdout)
            if r.returncode == 0 and seen and int(seen.group(1)) >= n:
                return
            if time.monotonic() > end:
                raise RuntimeError(f'the optimizer did not see {n} workers: {r.stdout} {r.stderr}')
            time.sleep(1.0)

    def experiment(self, opt: subprocess.Popen, n: int, seed: int, situations: int, budget: int,
                   root: str) -> dict:
        folder = os.path.join(root, f'w{n}-s{seed}-{situations}x{budget}')
        load0, wall0 = os.getloadavg(), time.time()
        r = subprocess.run([self.mtmb, 'experiment', 'start', '--algorithm', 'mtmb', '--budget', str(budget),
                            '--situations', str(situations), '--seed', str(seed),
                            '--set', json.dumps({'experiment': {'family': 'analytic', 'results_root': root}}),
                            '--results-dir', folder, '--timeout', '60'], env=self.env, capture_output=True,
                           text=True, timeout=120)
        if r.returncode:
            raise RuntimeError(f'experiment failed to start: {r.stdout} {r.stderr}')
        count = LineCounter(os.path.join(folder, res.LOG))
        samples = []            # (evaluations logged, optimizer CPU s), while it runs
        end = time.monotonic() + 3600
        while samples[-1:] == [] or samples[-1][0] < budget:
            if opt.poll() is not None or time.monotonic() > end:
                raise RuntimeError(f'the optimizer ended or stalled at {count()} evaluations')
            samples.append((count(), cpu_seconds(opt.pid)))
            time.sleep(0.1)
        load1 = os.getloadavg()
        rows = res.read_log(os.path.join(folder, res.LOG))
        times = [row['time'] for row in rows]
        skip = len(rows) // 10
        sustained = (len(rows) - 1 - skip) / (times[-1] - times[skip]) if times[-1] > times[skip] else None
        workers_used = len({row['worker'] for row in rows})
        return {'workers': n, 'seed': seed, 'situations': situations, 'budget': budget,
                'evaluations': len(rows), 'workers_used': workers_used,
                'evaluations_per_second': round(sustained, 1) if sustained else None,
                'overall_per_second': round(len(rows) / (times[-1] - times[0]), 1),
                'optimizer_cpu_ms_per_evaluation': cpu_per_evaluation(samples, len(rows)),
                'wall_s': round(time.time() - wall0, 1), 'load_before': [round(x, 2) for x in load0],
                'load_after': [round(x, 2) for x in load1], **metrics(rows, 2 * situations)}


def metrics(rows: list, tasks: int) -> dict:
    """Return the experiment's metrics from its log: tasks solved, solutions per solved task, QD-score, elites.

    Every reached cell holds an elite, the best fitness that reached it (an elite is replaced only by a
    strictly better one), so the log gives the archive's figures exactly.
    """
    best: dict = {}
    for r in rows:
        if r.get('cells') is not None:
            key = (int(r['task']), tuple(r['cells']))
            best[key] = max(best.get(key, float('-inf')), float(r['fitness']))
    again = comparison.recount(rows, tasks, load_config().scenario.max_time)
    return {'tasks_solved_pct': again['tasks_solved_pct'], 'solutions_per_solved_task':
            again['solutions_per_solved_task'], 'qd_score': sum(best.values()), 'elites': len(best)}


def median(runs: list, key: str) -> float:
    return statistics.median(r[key] for r in runs if r[key] is not None)


def reference_tree(commit: str, tmp: str) -> str:
    """Extract ``commit``'s tree (git archive) into tmp/reference and return its path."""
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    dest = os.path.join(tmp, 'reference')
    os.makedirs(dest)
    archive = subprocess.run(['git', '-C', root, 'archive', commit], capture_output=True, check=True).stdout
    subprocess.run(['tar', '-x', '-C', dest], input=archive, check=True)
    return dest


def top_profile(path: str, lines: int = 40) -> str:
    import io
    import pstats
    buf = io.StringIO()
    st = pstats.Stats(path, stream=buf)
    st.sort_stats('tottime').print_stats(lines)
    st.sort_stats('cumulative').print_stats(lines)
    return buf.getvalue()


def throughput_runs(args: argparse.Namespace, bench: 'Bench', counts: list, ref: str) -> list:
    """Run ``--repeats`` experiments per worker count (alternating with the reference's code); return the runs."""
    runs = []
    for n in counts:
        got = []
        for k in range(args.repeats):
            spec = [(k + 1, args.situations, args.budget)]
            if ref:     # before, then after, in turns: both see the same load
                runs += [dict(r, code=args.reference) for r in bench.run(n, spec, code=ref)]
            got += [dict(r, code='this') for r in bench.run(n, spec)]
        runs += got
        print(json.dumps({'workers': n, 'median_evaluations_per_second':
                          median(got, 'evaluations_per_second'),
                          'median_optimizer_cpu_ms': median(got, 'optimizer_cpu_ms_per_evaluation'),
                          'runs': got}), flush=True)
    return runs


def medians(out: dict, runs: list, counts: list, reference: str) -> None:
    """Add the medians per worker count to ``out`` (and the reference's, and this tree's ratios to them)."""
    keys = ('evaluations_per_second', 'optimizer_cpu_ms_per_evaluation', 'elites')
    out['medians'] = {str(n): {k: median([r for r in runs if r['workers'] == n and r['code'] == 'this'], k)
                               for k in keys} for n in counts}
    if not reference:
        return
    out['reference'] = reference
    out['reference_medians'] = {
        str(n): {k: median([r for r in runs if r['workers'] == n and r['code'] != 'this'], k)
                 for k in keys} for n in counts}
    out['ratios'] = {str(n): {
        'evaluations_per_second': round(out['medians'][str(n)]['evaluations_per_second']
                                        / out['reference_medians'][str(n)]['evaluations_per_second'], 3),
        'optimizer_cpu_ms_per_evaluation': round(
            out['medians'][str(n)]['optimizer_cpu_ms_per_evaluation']
            / out['reference_medians'][str(n)]['optimizer_cpu_ms_per_evaluation'], 3)}
        for n in counts}
    print(json.dumps({'after_over_before': out['ratios']}), flush=True)


def seed_comparison(args: argparse.Namespace, bench: 'Bench', counts: list, seeds: list) -> dict:
    """Run the seeds with 1 worker and with the most; return their metrics, statistics and Mann-Whitney tests."""
    runs = {str(n): bench.run(n, [(s, args.compare_situations, 250 * args.compare_situations) for s in seeds])
            for n in (1, max(counts))}
    cmp = collect(runs)
    for n, got in runs.items():
        cmp[n]['evaluations_per_second'] = [r['evaluations_per_second'] for r in got]
    return {'seeds': seeds, 'situations': args.compare_situations, 'tasks': 2 * args.compare_situations,
            'budget': 250 * args.compare_situations, 'values': cmp, **compare(cmp, '1', str(max(counts)))}


def write(args: argparse.Namespace, out: dict) -> None:
    """Print the JSON line (and the profile); with ``--publish``, write them there instead of the profile."""
    profile = out.pop('profile', None)
    line = json.dumps(out)
    print(line, flush=True)
    if args.publish:
        publish_line(args.publish, 'throughput.json', line)
        if profile:
            with open(os.path.join(args.publish, 'profile.txt'), 'w') as f:
                f.write(profile)
    elif profile:
        print(profile)


def main() -> int:
    args = parse()
    import domain_coordinator
    counts = [int(x) for x in args.workers.split(',')]
    seeds = [int(x) for x in args.seeds.split(',') if x.strip()]
    tmp = tempfile.mkdtemp(prefix='mtmb-throughput-')
    out: dict = {'bench': 'optimizer_throughput', 'cpus': os.cpu_count(), 'load_start': os.getloadavg(),
                 'budget': args.budget, 'situations': args.situations, 'per_process': args.per_process,
                 'commit': _commit()}
    with domain_coordinator.domain_id(selector=ros_env.test_domain_ids()) as domain:
        env = ros_env.child_env(domain_id=domain, force_domain=True, PYTHONUNBUFFERED='1',
                                ROS_LOG_DIR=os.path.join(tmp, 'logs'))
        bench = Bench(args, env, tmp)
        try:
            bench.start_workers(max(counts))
            ref = reference_tree(args.reference, tmp) if args.reference else ''
            out['runs'] = runs = throughput_runs(args, bench, counts, ref)
            medians(out, runs, counts, args.reference if ref else '')
            if args.profile:
                prof = os.path.join(tmp, 'optimizer.prof')
                got = bench.run(max(counts), [(1, args.situations, args.budget)], profile=prof)
                out['profiled_run'] = got[0]
                out['profile'] = top_profile(prof)
            if seeds:
                out['comparison'] = seed_comparison(args, bench, counts, seeds)
        finally:
            stop(bench.workers)
    out['load_end'] = os.getloadavg()
    write(args, out)
    shutil.rmtree(tmp, ignore_errors=True)
    return 0


def _commit() -> str:
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    return subprocess.run(['git', '-C', root, 'rev-parse', 'HEAD'], capture_output=True, text=True).stdout.strip()


if __name__ == '__main__':
    sys.exit(main())
