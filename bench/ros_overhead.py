"""Cost of running episodes over ROS, measured side by side in one run.

The same episodes (situation 2 of seed 0, a few right-hand and both-hand commands) are run in-process, on a
composed worker (sim_node + wbc_node in one process), on a separate pair (two processes), interleaved job by
job (each job starting with another of the three) so that all three see the same load, and then on two
composed workers at once (each job twice, longest first). Each worker first runs one warm-up episode (it
prepares the situation's fault-time snapshot).
Prints the ratios to in-process time per episode (the median over the jobs of each job's ratio, the three
runs of a job being back to back, so that a load spike on this shared machine moves one job, not the figure;
the ratio of the summed times is printed too), the episodes per second with 1 and 2 workers, and one JSON
line. The separate pair runs as `mtmb up --separate` does (the controller answers 16 control periods per
round trip, see wbc_node). Runs on a ROS domain of its own with localhost discovery.
Usage: python bench/ros_overhead.py [--repeats 2]
"""

import argparse
import json
import os
import signal
import subprocess
import sys
import time

import numpy as np

from mtmb_ros import ros_env

DOMAIN = ros_env.test_domain_id()
ros_env.apply(domain_id=DOMAIN, force_domain=True)

COMMANDS = [('right', (0.75, 0.75)), ('right', (0.0, 1.0)), ('both', (0.3, 1.0, 0.6, 1.2)), ('right', (0.5, 1.2))]


def start(module, ns):
    return subprocess.Popen([sys.executable, '-m', module, '--ros-args', '-r', f'__ns:={ns}'],
                            env=ros_env.child_env(domain_id=DOMAIN, force_domain=True), start_new_session=True,
                            stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)


def stop(procs):
    for p in procs:
        if p.poll() is None:
            os.killpg(p.pid, signal.SIGINT)
    for p in procs:
        try:
            p.wait(10)
        except subprocess.TimeoutExpired:
            os.killpg(p.pid, signal.SIGKILL)
            p.wait()


def interleaved(node, ex, ev, s, msg, jobs):
    """Run every job in-process, on a composed worker and on a separate pair in turn; return the times of each.

    Both set-ups are up at once and each job runs in-process, composed and separate in turn, so that the three
    see the same machine load (this machine is shared); an idle worker costs nothing.
    """
    from mtmb_ros.nodes import convert
    from mtmb_ros.nodes.episode_client import EpisodeClient
    setups = (('composed', [('mtmb_ros.nodes.worker', '/b0')]),
              ('separate', [('mtmb_ros.nodes.sim_node', '/b1'), ('mtmb_ros.nodes.wbc_node', '/b1')]))
    times = {'inproc': [], 'composed': [], 'separate': []}
    procs = [start(m, ns) for _, modules in setups for m, ns in modules]
    try:
        clients = {label: EpisodeClient(node, modules[0][1]) for label, modules in setups}
        for client in clients.values():
            client.wait_ready(ex, timeout=120)
            client.run(ex, msg, 0, (0.75, 0.75))                       # warm-up: both nodes prepare
        runs = [('inproc', lambda hands, cmd: ev.evaluate(s, hands, cmd))]
        runs += [(label, lambda hands, cmd, c=client: c.run(ex, msg, convert.HANDS_TO_MSG[hands], cmd))
                 for label, client in clients.items()]
        for j, (hands, cmd) in enumerate(jobs):
            # The three runs of a job in turn, starting with a different one each job: a machine that
            # slows down for a few seconds then weighs on no variant more than on the others.
            for label, run in runs[j % 3:] + runs[:j % 3]:
                t0 = time.perf_counter()
                run(hands, cmd)
                times[label].append(time.perf_counter() - t0)
    finally:
        stop(procs)
    return times


def two_workers(node, ex, msg, jobs, composed_times):
    """Run every job twice on two composed workers at once; return the episodes per second."""
    from mtmb_ros.nodes import convert
    from mtmb_ros.nodes.episode_client import EpisodeClient
    procs = [start('mtmb_ros.nodes.worker', ns) for ns in ('/c0', '/c1')]
    try:
        clients = [EpisodeClient(node, ns) for ns in ('/c0', '/c1')]
        for c in clients:
            c.wait_ready(ex, timeout=120)
            c.run(ex, msg, 0, (0.75, 0.75))
        t0 = time.perf_counter()
        pending = {}
        # Longest first (durations from the composed runs above): a batch this small would otherwise end
        # with one worker idle while the other runs a 10 s episode; an optimizer's queue has no such end.
        order = np.argsort(-np.array(composed_times), kind='stable')
        queue = [jobs[i] for i in order for _ in range(2)]
        while queue or pending:
            for c in clients:
                if c not in pending and queue:
                    hands, cmd = queue.pop(0)
                    pending[c] = c.start(ex, msg, convert.HANDS_TO_MSG[hands], cmd)
            ex.spin_once(timeout_sec=0.01)
            for c in list(pending):
                if pending[c] in c.results:
                    c.results.pop(pending.pop(c))
        return 2 * len(jobs) / (time.perf_counter() - t0)
    finally:
        stop(procs)


def summary(times, two, episodes):
    """Return the bench's JSON line from the times of :func:`interleaved` and the rate of :func:`two_workers`."""
    t_inproc = float(np.mean(times['inproc']))
    results = {label: float(np.mean(times[label])) for label in ('composed', 'separate')}
    ratio = {label: float(np.median(np.array(times[label]) / np.array(times['inproc'])))
             for label in ('composed', 'separate')}
    one = 1.0 / results['composed']
    return {'bench': 'ros_overhead', 'episodes': episodes, 'inproc_s_per_episode': round(t_inproc, 3),
            'composed_ratio': round(ratio['composed'], 3), 'separate_ratio': round(ratio['separate'], 3),
            'composed_ratio_of_sums': round(results['composed'] / t_inproc, 3),
            'separate_ratio_of_sums': round(results['separate'] / t_inproc, 3),
            'episodes_per_s_1_worker': round(one, 3), 'episodes_per_s_2_workers': round(two, 3),
            'two_worker_speedup': round(two / one, 3)}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--repeats', type=int, default=2, help='passes over the command list')
    args = ap.parse_args(argv)
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from mtmb_ros.config import load_config
    from mtmb_ros.experiment.situations import sample_situation
    from mtmb_ros.nodes import convert
    from mtmb_ros.scenario.episode import Evaluator

    ev = Evaluator(load_config())
    s = sample_situation(2, 0, ev)
    msg = convert.situation_to_msg(s)
    jobs = COMMANDS * args.repeats

    rclpy.init()
    node = rclpy.create_node('ros_overhead_bench')
    ex = SingleThreadedExecutor()
    ex.add_node(node)
    try:
        times = interleaved(node, ex, ev, s, msg, jobs)
        two = two_workers(node, ex, msg, jobs, times['composed'])
    finally:
        ex.shutdown()
        node.destroy_node()
        rclpy.shutdown()
    out = summary(times, two, len(jobs))
    t_inproc, one = float(np.mean(times['inproc'])), 1.0 / float(np.mean(times['composed']))
    print(f"{len(jobs)} episodes: in-process {t_inproc:.2f} s each; composed worker x{out['composed_ratio']:.2f} "
          f"(sums x{out['composed_ratio_of_sums']:.2f}), separate processes x{out['separate_ratio']:.2f} "
          f"(sums x{out['separate_ratio_of_sums']:.2f}); episodes/s: 1 worker {one:.2f}, 2 workers {two:.2f} "
          f"(x{out['two_worker_speedup']:.2f})")
    print(json.dumps(out))


if __name__ == '__main__':
    main()
