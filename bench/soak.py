"""Soak: thousands of Talos episodes on one worker over ROS, with the resident memory of every process sampled.

It starts one Talos worker (composed, or ``--separate``: sim_node and wbc_node as two processes) and the
optimizer with ``mtmb up``'s launcher (LOCALHOST discovery, a ROS domain of its own), runs a random-search
experiment of ``--episodes`` evaluations through ``start_experiment`` (results in a temporary folder), and reads
``VmRSS`` of each process (and its children) from /proc once a second. The growth is measured from the
``--warmup`` evaluation (default 10% of the episodes: caches, the situation snapshots and the allocator have
settled by then) to the last sample taken while evaluating (the final write is left out: it imports matplotlib
for the plots, tens of MB that are not the run's growth):

    {"bench": "soak", "episodes": 2000, "rss_growth_pct": {"/optimizer_node": .., "/worker_0/worker": ..}, ...}

Run: ``.venv/bin/python bench/soak.py`` (2,000 episodes, about 10 minutes on a free core) or with a smaller
``--episodes``; ``--workers 2`` spreads them over two workers. The bar is a growth under 5%, and file
descriptors and threads flat: the JSON gives each process's count at the warm-up, at the end, and their
minimum and maximum over the samples in between.
"""

import argparse
import json
import os
import shutil
import sys
import tempfile
import time


def parse():
    p = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    p.add_argument('--episodes', type=int, default=2000)
    p.add_argument('--warmup', type=int, default=None, help='evaluation from which growth is measured '
                   '(default: 10%% of --episodes)')
    p.add_argument('--situations', type=int, default=2)
    p.add_argument('--separate', action='store_true', help='sim_node and wbc_node as two processes')
    p.add_argument('--workers', type=int, default=1, help='worker namespaces (episodes spread over them)')
    p.add_argument('--keep', help='keep the results in this folder (default: a temporary one, removed)')
    return p.parse_args()


def process_tree(pid):
    """Return ``pid`` and its descendants that still exist."""
    tree, todo = [], [pid]
    while todo:
        p = todo.pop()
        if p in tree:
            continue
        try:
            with open(f'/proc/{p}/task/{p}/children') as f:
                todo.extend(int(c) for c in f.read().split())
        except (OSError, ValueError):
            continue
        tree.append(p)
    return tree


def rss_kb(pid):
    """Return the resident set of ``pid`` and its descendants (kB), or 0 if it is gone."""
    total = 0
    for p in process_tree(pid):
        try:
            with open(f'/proc/{p}/status') as f:
                total += sum(int(line.split()[1]) for line in f if line.startswith('VmRSS:'))
        except (OSError, ValueError):
            continue
    return total


def fds_threads(pid):
    """Return (open file descriptors, threads) of ``pid`` and its descendants, or (0, 0) if it is gone."""
    fds = threads = 0
    for p in process_tree(pid):
        try:
            fds += len(os.listdir(f'/proc/{p}/fd'))
            threads += len(os.listdir(f'/proc/{p}/task'))
        except OSError:
            continue
    return fds, threads


def soak_launcher(args, out):
    """Return the launcher of the optimizer and ``--workers`` workers, the optimizer's results under ``out``."""
    from mtmb_ros.cli.launch_plan import pin_optimizer_to_plan, plan_nodes
    from mtmb_ros.cli.supervisor import Launcher
    specs, _ = plan_nodes({}, args.workers, separate=args.separate)
    pin_optimizer_to_plan(specs)
    for s in specs:
        if s.executable == 'optimizer_node':
            s.parameters = dict(s.parameters, results_root=out)
    return Launcher(specs, log_dir=os.path.join(out, 'logs'), timeout=120)


def run_sampled(args, out, launcher):
    """Run the experiment of ``--episodes`` random evaluations; sample every process once a second meanwhile.

    Returns the samples (evaluations, running, {label: rss kB}, {label: (fds, threads)}).
    """
    from mtmb_ros.cli.ros_tools import call_service, Session
    from mtmb_interfaces.srv import GetStatus, StartExperiment
    samples = []

    def sample(evaluations, running):
        samples.append((evaluations, running, {c.spec.label: rss_kb(c.proc.pid) for c in launcher.children},
                        {c.spec.label: fds_threads(c.proc.pid) for c in launcher.children}))
    req = StartExperiment.Request(algorithm='random', budget=args.episodes, situations=args.situations, seed=1,
                                  config_yaml=json.dumps({'experiment': {'results_root': out,
                                                                         'checkpoint_every': 100}}),
                                  results_dir=os.path.join(out, 'soak'))
    with Session() as s:
        r = call_service(s, '/start_experiment', StartExperiment, req, 60.0)
        if not r.success:
            raise RuntimeError(r.message)
        last_print = 0.0
        while True:
            s.spin_for(1.0)
            st = call_service(s, '/get_status', GetStatus, GetStatus.Request(), 60.0).status
            # The final write (summary, archives, plots: matplotlib is imported then, tens of MB) is not the
            # run's growth: only samples taken while evaluating count.
            sample(st.progress.evaluations, st.state == 'running' and 'situation' not in st.message)
            if time.time() - last_print > 30:
                last_print = time.time()
                print(f'soak: {st.progress.evaluations}/{args.episodes} ({st.message})', flush=True)
            if st.state in ('done', 'failed', 'idle') and 'writing' not in st.message:
                break
    if st.state != 'done':
        raise RuntimeError(f'the experiment ended {st.state}: {st.message}')
    return samples


def main():
    args = parse()
    from mtmb_ros import ros_env
    # A domain of its own (never the user's 42), localhost discovery, before rclpy is imported.
    ros_env.apply(domain_id=ros_env.test_domain_id(), force_domain=True)
    from mtmb_ros.studies.speed.soak import summarize, table

    warmup = args.warmup if args.warmup is not None else max(1, args.episodes // 10)
    out = os.path.abspath(args.keep) if args.keep else tempfile.mkdtemp(prefix='mtmb-soak-')
    os.makedirs(out, exist_ok=True)
    launcher = soak_launcher(args, out)
    state = {'code': 0}

    def guarded(_launcher):
        try:
            t0 = time.time()
            found = summarize(run_sampled(args, out, launcher), warmup)    # mtmb_ros/studies/speed/soak.py
            print('\n'.join(table(found)))
            print(json.dumps({'bench': 'soak', 'episodes': args.episodes, 'warmup': warmup, **found,
                              'wall_time_s': round(time.time() - t0, 1), 'separate': args.separate,
                              'workers': args.workers}), flush=True)
        except Exception as e:     # report, then let the launcher stop the nodes
            print(f'soak: {e}', flush=True)
            state['code'] = 1
    try:
        code = launcher.run(duration=0.0, on_ready=guarded)
    finally:
        if not args.keep:
            shutil.rmtree(out, ignore_errors=True)
    return code or state['code']


if __name__ == '__main__':
    sys.exit(main())
