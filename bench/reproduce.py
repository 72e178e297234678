#!/usr/bin/env python3
"""Reproduce the paper's comparison: MTMB-MAP-Elites against random, grid and task-wise MAP-Elites on Talos.

    make reproduce                                 # config/reproduce.yaml: 25 evaluations per task (reduced)
    .venv/bin/python bench/reproduce.py --config config/reproduce125.yaml --out results/reproduce125 \
        --publish results/published/reproduce125   # the paper's 125 evaluations per task, 12 tasks
    .venv/bin/python bench/reproduce.py --config config/paper.yaml --out results/paper   # the full protocol

It starts the workers and the optimizer (``mtmb up``'s launcher, LOCALHOST discovery, the project's domain),
runs every algorithm of ``compare.algorithms`` ``compare.replications`` times (seeds 1..R) on the same situations
(``experiment.situation_seed``) through the optimizer's services, one experiment after the other, then:

- re-runs every distinct solution with a ``compare.stability_time`` (15 s) timeout (the paper's stability
  check) and reports the share that fall after 10 s;
- writes ``comparison.md`` / ``comparison.json`` (per algorithm mean +- std and median [25%, 75%] of % solved
  and of solutions per solved task, two-sided Mann-Whitney U tests of MTMB-MAP-Elites against each baseline,
  the paper's figures beside them; mtmb_ros/studies/comparison/stats.py), ``comparison.png`` (Fig. 2: median,
  25-75% and 5-95% over replications against evaluations), ``provenance.json`` (the commit and wall time of
  every run that worked on the folder),
  ``stability.json``, ``dataset.npz`` + ``dataset.schema.json`` (every evaluation, see
  mtmb_ros/experiment/dataset.py), and the measured episode cost with the extrapolated wall time of the paper's
  full protocol.

Finished experiments are kept: running it again on the same ``--out`` resumes where it stopped (an interrupted
experiment resumes from its log). ``--publish DIR`` copies the small outputs (report, plot, stability check,
provenance, each experiment's summary.json and gzipped log) into DIR; ``--report-only`` reports finished
experiments without starting nodes. ``--analytic`` runs the same pipeline on analytic workers (seconds; a check
of the tooling, not a result about Talos).
"""

import argparse
import json
import os
import sys
import time

from mtmb_ros import ros_env
from mtmb_ros.studies.comparison.reproduction import (choose_solutions, publish, record_elapsed, record_provenance,
                                                      report)

ros_env.apply()

HERE = os.path.dirname(os.path.abspath(__file__))


def parse():
    p = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    p.add_argument('--config', default=os.path.join(os.path.dirname(HERE), 'config', 'reproduce.yaml'))
    p.add_argument('--out', default='results/reproduce', help='folder of the comparison (resumed if it exists)')
    p.add_argument('--workers', type=int, default=None, help='workers (default: the config launch.workers)')
    p.add_argument('--replications', type=int, default=None)
    p.add_argument('--algorithms', nargs='+', default=None)
    p.add_argument('--analytic', action='store_true', help='analytic workers and family (tooling check)')
    p.add_argument('--no-posture', action='store_true', help='dataset without fault-time postures (faster)')
    p.add_argument('--publish', default=None, metavar='DIR',
                   help='also copy the small outputs (report, plot, stability, summaries, gzipped logs) into DIR')
    p.add_argument('--report-only', action='store_true',
                   help='start no node: report (and publish) the finished experiments of --out as they are')
    return p.parse_args()


def main():
    args = parse()
    from mtmb_ros.cli import launch_plan
    from mtmb_ros.cli.supervisor import Launcher
    from mtmb_ros.config import load_config
    cfg = load_config(args.config)
    compare = dict(cfg.raw.get('compare') or {})
    algorithms = args.algorithms or compare.get('algorithms', ['mtmb', 'random', 'grid', 'taskwise'])
    reps = args.replications or int(compare.get('replications', 3))
    out = os.path.abspath(args.out)
    os.makedirs(out, exist_ok=True)
    if args.report_only:
        return report_only(out, algorithms, reps, cfg, args)
    raw = launch_plan.load_config(args.config)
    workers = args.workers or (raw.get('launch') or {}).get('workers', 2)
    overrides = {'experiment': {'results_root': out}}
    if args.analytic:
        overrides['experiment']['family'] = 'analytic'
        raw['launch'] = dict(raw.get('launch') or {}, nodes=[
            {'executable': 'optimizer_node'}, {'executable': 'analytic_worker', 'per_worker': True}])
    specs, _ = launch_plan.plan_nodes(raw, workers, config_path=args.config)
    namespaces = sorted({s.namespace for s in specs if s.executable in ('worker', 'sim_node', 'analytic_worker')})
    for s in specs:
        if s.executable == 'optimizer_node':
            # Its results root is the comparison's folder: every experiment and the situation cache go there.
            s.parameters = dict(s.parameters, workers=namespaces, results_root=out)
    launcher = Launcher(specs, log_dir=os.path.join(out, 'logs'), timeout=(raw.get('launch') or {}).get(
        'timeout', 60))
    state = {'code': 0}
    t0 = time.time()
    record_provenance(out, workers)

    def body(_launcher):
        try:
            folders = run_all(out, algorithms, reps, overrides, t0)
            stability = None if args.analytic else stability_check(out, folders, namespaces, cfg, compare)
            record_elapsed(out, time.time() - t0)
            report(out, folders, algorithms, cfg, stability, workers, not args.no_posture)
            if args.publish:
                publish(out, folders, algorithms, os.path.abspath(args.publish))
        except Exception as e:    # report, then let the launcher stop the nodes
            import traceback
            traceback.print_exc()
            print(f'reproduce: {e}', flush=True)
            state['code'] = 1
    code = launcher.run(duration=0.0, on_ready=body)
    return code or state['code']


def call(s, name, srv, req, timeout=60.0):
    from mtmb_ros.cli.ros_tools import call_service
    return call_service(s, name, srv, req, timeout)


def report_only(out, algorithms, reps, cfg, args):
    """Report the experiments of ``out`` that are done (the first ``reps`` replications), without nodes."""
    from mtmb_ros.experiment import results as res
    folders = {a: [os.path.join(out, f'{a}-r{r}') for r in range(reps)] for a in algorithms}
    unfinished = [f for fs in folders.values() for f in fs if not os.path.exists(os.path.join(f, 'summary.json'))
                  or res.read_json(os.path.join(f, 'summary.json')).get('state') != 'done']
    if unfinished:
        print('reproduce: not done yet: ' + ', '.join(os.path.basename(f) for f in unfinished), flush=True)
        return 1
    path = os.path.join(out, 'stability.json')
    stability = res.read_json(path) if os.path.exists(path) else None
    if stability is not None and 'solutions' not in stability:
        stability = None          # an interrupted check (episodes only): not a result
    report(out, folders, algorithms, cfg, stability, None, not args.no_posture)
    if args.publish:
        publish(out, folders, algorithms, os.path.abspath(args.publish))
    return 0


def run_all(out, algorithms, reps, overrides, t_start):
    """Run (or resume, or skip when done) every experiment; return {algorithm: [folders]}."""
    from mtmb_interfaces.srv import StartExperiment
    from mtmb_ros.cli import experiment
    from mtmb_ros.cli.ros_tools import Session
    folders = {a: [] for a in algorithms}
    with Session() as s:
        for r in range(reps):
            for a in algorithms:
                folder = os.path.join(out, f'{a}-r{r}')
                folders[a].append(folder)
                summary = os.path.join(folder, 'summary.json')
                if os.path.exists(summary) and json.load(open(summary)).get('state') == 'done':
                    print(f'{a} replication {r}: done already', flush=True)
                    continue
                req = StartExperiment.Request(algorithm=a, seed=r + 1, results_dir=folder,
                                              config_yaml=json.dumps(overrides))
                resp = call(s, '/start_experiment', StartExperiment, req)
                if not resp.success:
                    raise RuntimeError(f'{a} replication {r}: {resp.message}')
                t0, last = time.time(), 0.0
                while True:
                    s.spin_for(2.0)
                    st = experiment.status_of(s, '/', resp.results_dir, 60.0)
                    if time.time() - last > 60:
                        last = time.time()
                        p = st.progress
                        print(f'{a} r{r}: {p.evaluations}/{p.budget}, {p.tasks_solved_pct:.1f}% solved, '
                              f'{p.solutions_per_solved_task:.2f} sol/solved, {p.evaluations_per_second:.2f} '
                              f'eval/s', flush=True)
                    if st.state in experiment.ENDED:
                        break
                if st.state != 'done':
                    raise RuntimeError(f'{a} replication {r} ended {st.state}: {st.message}')
                print(f'{a} replication {r}: {st.message} ({time.time() - t0:.0f} s)', flush=True)
                record_elapsed(out, time.time() - t_start)
    return folders


def stability_check(out, folders, namespaces, cfg, compare):
    """Re-run every distinct solution with the longer timeout on the workers; return the stability dict."""
    from mtmb_interfaces.msg import ContactTargets
    from mtmb_ros.cli.ros_tools import Session
    from mtmb_ros.nodes.episode_client import EpisodeClient
    from mtmb_ros.scenario.situation import situation_from_dict
    from mtmb_ros.nodes import convert
    path = os.path.join(out, 'stability.json')
    t_long = float(compare.get('stability_time', 15.0))
    f_max = cfg.scenario.max_time
    todo = {}
    for fs in folders.values():
        for folder in fs:
            sits = {d['id']: d for d in json.load(open(os.path.join(folder, 'situations.json')))}
            for t in json.load(open(os.path.join(folder, 'archives.json'))):
                for e in t['elites']:
                    if e['fitness'] >= f_max - 1e-9:
                        key = (t['situation'], t['hands'], tuple(round(c, 12) for c in e['command']))
                        todo.setdefault(key, sits[t['situation']])
    population = choose_solutions(todo, int(compare.get('stability_sample', 0) or 0))
    chosen = set(population)
    done = json.load(open(path))['episodes'] if os.path.exists(path) else []
    done = [d for d in done if (d['situation'], d['hands'], tuple(d['command'])) in chosen]
    seen = {(d['situation'], d['hands'], tuple(d['command'])) for d in done}
    queue = [k for k in population if k not in seen]
    print(f'stability: {len(todo)} distinct solutions, {len(population)} checked, {len(queue)} to re-run with a '
          f'{t_long:g} s timeout', flush=True)
    hands_msg = {'right': ContactTargets.HANDS_RIGHT, 'both': ContactTargets.HANDS_BOTH}
    with Session() as s:
        clients = [EpisodeClient(s.node, ns) for ns in namespaces]
        for c in clients:
            c.wait_ready(s.executor, 60.0)
        busy = {}
        while queue or busy:
            for c in clients:
                if c not in busy and queue:
                    key = queue.pop(0)
                    sit = convert.situation_to_msg(situation_from_dict(todo[key], cfg.scenario))
                    busy[c] = (key, c.start(s.executor, sit, hands_msg[key[1]], key[2], t_long))
            s.executor.spin_once(timeout_sec=0.05)
            for c, (key, ep) in list(busy.items()):
                if ep in c.results:
                    r = c.results.pop(ep)
                    done.append({'situation': key[0], 'hands': key[1], 'command': list(key[2]),
                                 'fitness': r.fitness, 'status': r.status})
                    del busy[c]
                    with open(path, 'w') as f:
                        json.dump({'stability_time': t_long, 'episodes': done}, f, indent=1)
    fell = [d for d in done if d['fitness'] < t_long - 1e-9]
    result = {'stability_time': t_long, 'distinct_solutions': len(todo), 'solutions': len(done),
              'fell_after_f_max': len(fell),
              'share_fell': len(fell) / len(done) if done else 0.0,
              'statuses_of_falls': sorted({d['status'] for d in fell}), 'episodes': done}
    with open(path, 'w') as f:
        json.dump(result, f, indent=1)
    print(f'stability: {len(fell)} of {len(done)} solutions fall between {f_max:g} and {t_long:g} s', flush=True)
    return result


if __name__ == '__main__':
    sys.exit(main())
