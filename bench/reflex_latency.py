#!/usr/bin/env python3
"""Latency of ``select_contact``: round trips from a client to a real ``reflex_node`` process, and its own time.

    .venv/bin/python bench/reflex_latency.py --model results/published/reflex/reflex-both.joblib [--calls 200]

Starts ``reflex_node`` with the model (without ``--model``: a small model trained here on the analytic
family), waits for the service, sends ``--calls`` requests one after the other and prints the median, 95th percentile
and maximum of the round trip and of the node's ``compute_time``, then one JSON line. The node is stopped at
the end. A Talos model gets Talos requests (D-Reflex's start posture, a wall drawn from the scenario's ranges:
the reach views compute the hands' positions from them); another gets random feature vectors of its size.
"""

import argparse
import json
import os
import signal
import subprocess
import sys
import tempfile
import time

import numpy as np

from mtmb_ros import ros_env


def small_model(folder):
    """Train and save a model on 3 analytic situations; return its path."""
    from mtmb_ros.experiment import results as res
    from mtmb_ros.reflex import candidates as cand, data, training
    from mtmb_ros.studies.reflex import evaluation
    fam = evaluation.Family('analytic')
    r = evaluation.train_chunk((fam, os.path.join(folder, 'train'), 7, 3, 180, os.path.join(folder, '.sits')))
    seed, names, feats = evaluation.read_features(r['folder'])
    ts = data.from_log_rows(res.read_log(os.path.join(r['folder'], res.LOG)), lambda k: feats.get(k[1]), seed,
                            names, fam.f_max, 'analytic')
    sc = fam.cfg.scenario
    m = training.train(ts, {'right': cand.grid('right', sc, 11), 'both': cand.grid('both', sc, 4)}, estimator='hgb')
    path = os.path.join(folder, 'reflex.joblib')
    m.save(path)
    return path


def requests(m, calls):
    """Return ``calls`` requests for model ``m``: Talos situations if its features are Talos', else random vectors."""
    from mtmb_interfaces.srv import SelectContact
    from mtmb_ros.reflex import reach
    rng = np.random.default_rng(0)
    if not reach.has_posture(m.feature_names):
        return [SelectContact.Request(features=list(rng.normal(0.0, 0.1, len(m.feature_names))))
                for _ in range(calls)]
    from mtmb_ros.config import load_config
    from mtmb_ros.scenario.episode import Evaluator
    from mtmb_ros.sim import simulator as simmod
    ev = Evaluator(load_config())
    ev.ctl.reset(ev.q_start)
    st = simmod.pin_to_robot_state(ev.ctl, 0.0)
    sc = ev.cfg.scenario
    return [SelectContact.Request(posture_q=list(st.q), base_pose=list(st.base_qpos),
                                  wall_distance=float(rng.uniform(*sc.wall_distance)),
                                  wall_angle=float(rng.uniform(*sc.wall_angle))) for _ in range(calls)]


def main():
    ros_env.apply()
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--model', default=None)
    ap.add_argument('--calls', type=int, default=200)
    args = ap.parse_args()
    import rclpy
    from mtmb_interfaces.srv import SelectContact
    from mtmb_ros.reflex.model import load_model
    tmp = tempfile.mkdtemp(prefix='reflex-latency-')
    path = args.model or small_model(tmp)
    m = load_model(path)
    reqs = requests(m, args.calls)
    ns = f'/latency{os.getpid()}'
    proc = subprocess.Popen([sys.executable, '-m', 'mtmb_ros.nodes.reflex_node', '--ros-args', '-r', f'__ns:={ns}',
                             '-p', f'model:={path}'], env=ros_env.child_env(), start_new_session=True,
                            stdin=subprocess.DEVNULL)
    rclpy.init()
    node = rclpy.create_node('reflex_latency_client')
    try:
        cli = node.create_client(SelectContact, f'{ns}/select_contact')
        end = time.monotonic() + 120
        while not cli.service_is_ready():
            if time.monotonic() > end or proc.poll() is not None:
                raise SystemExit('select_contact did not come up')
            rclpy.spin_once(node, timeout_sec=0.05)
        rtt, own = [], []
        for req in reqs:
            t0 = time.perf_counter()
            fut = cli.call_async(req)
            while not fut.done():
                rclpy.spin_once(node, timeout_sec=0.001)
            rtt.append(time.perf_counter() - t0)
            resp = fut.result()
            if not resp.success:
                raise SystemExit(f'select_contact refused: {resp.message}')
            own.append(resp.compute_time)
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
        os.killpg(proc.pid, signal.SIGINT)
        try:
            proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()

    def ms(v, q):
        return round(1000 * float(np.percentile(v, q)), 2)
    row = {'bench': 'reflex_latency', 'model': path, 'features': len(m.feature_names),
           'candidates': {h: len(c) for h, c in m.candidates.items()}, 'calls': args.calls,
           'round_trip_ms': {'median': ms(rtt, 50), 'p95': ms(rtt, 95), 'max': ms(rtt, 100)},
           'compute_ms': {'median': ms(own, 50), 'p95': ms(own, 95), 'max': ms(own, 100)}}
    print(f"select_contact over {args.calls} calls ({row['features']} features, candidates {row['candidates']}): "
          f"round trip median {row['round_trip_ms']['median']} ms, p95 {row['round_trip_ms']['p95']} ms; "
          f"in the node median {row['compute_ms']['median']} ms, p95 {row['compute_ms']['p95']} ms")
    print(json.dumps(row))


if __name__ == '__main__':
    main()
