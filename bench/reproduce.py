#!/usr/bin/env python3
"""Reproduce the paper's comparison: MTMB-MAP-Elites against random, grid and task-wise MAP-Elites on Talos.

    make reproduce                                 # config/reproduce.yaml: the reduced scale (about an hour here)
    .venv/bin/python bench/reproduce.py --config config/paper.yaml --out results/paper   # the full protocol

It starts the workers and the optimizer (``mtmb up``'s launcher, LOCALHOST discovery, the project's domain),
runs every algorithm of ``compare.algorithms`` ``compare.replications`` times (seeds 1..R) on the same situations
(``experiment.situation_seed``) through the optimizer's services, one experiment after the other, then:

- re-runs every distinct solution with a ``compare.stability_time`` (15 s) timeout (the paper's stability
  check) and reports the share that fall after 10 s;
- writes ``comparison.md`` / ``comparison.json`` (mean +- std of % solved and of solutions per solved task, the
  paper's figures beside them), ``comparison.png`` (Fig. 2: median, 25-75% and 5-95% over replications),
  ``stability.json``, ``dataset.npz`` + ``dataset.schema.json`` (every evaluation, see
  mtmb_ros/experiment/dataset.py), and the measured episode cost with the extrapolated wall time of the paper's
  full protocol.

Finished experiments are kept: running it again on the same ``--out`` resumes where it stopped (an interrupted
experiment resumes from its log). ``--analytic`` runs the same pipeline on analytic workers (seconds; a check
of the tooling, not a result about Talos).
"""

import argparse
import json
import os
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.dirname(HERE))

from mtmb_ros import ros_env  # noqa: E402

ros_env.apply()

PAPER = {'mtmb': (67.8, 3.7, 10.2, 0.8), 'random': (47.0, 2.8, 4.9, 0.4), 'grid': (57.9, 4.3, 3.4, 0.3),
         'taskwise': (47.1, 2.6, 4.9, 0.4)}
NAMES = {'mtmb': 'MTMB-MAP-Elites', 'random': 'Random search', 'grid': 'Grid search',
         'taskwise': 'Task-wise MAP-Elites'}
PAPER_PROTOCOL = {'algorithms': 4, 'replications': 25, 'budget': 25000}


def parse():
    p = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    p.add_argument('--config', default=os.path.join(os.path.dirname(HERE), 'config', 'reproduce.yaml'))
    p.add_argument('--out', default='results/reproduce', help='folder of the comparison (resumed if it exists)')
    p.add_argument('--workers', type=int, default=None, help='workers (default: the config launch.workers)')
    p.add_argument('--replications', type=int, default=None)
    p.add_argument('--algorithms', nargs='+', default=None)
    p.add_argument('--analytic', action='store_true', help='analytic workers and family (tooling check)')
    p.add_argument('--no-posture', action='store_true', help='dataset without fault-time postures (faster)')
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

    def body(_launcher):
        try:
            folders = run_all(out, algorithms, reps, overrides)
            stability = None if args.analytic else stability_check(out, folders, namespaces, cfg, compare)
            report(out, folders, algorithms, cfg, stability, time.time() - t0, workers, not args.no_posture)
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


def run_all(out, algorithms, reps, overrides):
    """Run (or resume, or skip when done) every experiment; return {algorithm: [folders]}."""
    from mtmb_interfaces.srv import GetStatus, StartExperiment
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
                    st = call(s, '/get_status', GetStatus, GetStatus.Request()).status
                    if time.time() - last > 60:
                        last = time.time()
                        p = st.progress
                        print(f'{a} r{r}: {p.evaluations}/{p.budget}, {p.tasks_solved_pct:.1f}% solved, '
                              f'{p.solutions_per_solved_task:.2f} sol/solved, {p.evaluations_per_second:.2f} '
                              f'eval/s', flush=True)
                    if st.state in ('done', 'failed', 'idle') and 'writing' not in st.message:
                        break
                if st.state != 'done':
                    raise RuntimeError(f'{a} replication {r} ended {st.state}: {st.message}')
                print(f'{a} replication {r}: {st.message} ({time.time() - t0:.0f} s)', flush=True)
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
    done = json.load(open(path))['episodes'] if os.path.exists(path) else []
    seen = {(d['situation'], d['hands'], tuple(d['command'])) for d in done}
    queue = [k for k in sorted(todo) if k not in seen]
    print(f'stability: {len(todo)} distinct solutions, {len(queue)} to re-run with a {t_long:g} s timeout',
          flush=True)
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
    result = {'stability_time': t_long, 'solutions': len(done), 'fell_after_f_max': len(fell),
              'share_fell': len(fell) / len(done) if done else 0.0,
              'statuses_of_falls': sorted({d['status'] for d in fell}), 'episodes': done}
    with open(path, 'w') as f:
        json.dump(result, f, indent=1)
    print(f'stability: {len(fell)} of {len(done)} solutions fall between {f_max:g} and {t_long:g} s', flush=True)
    return result


def mean_std(values):
    import numpy as np
    v = np.asarray(values, dtype=float)
    return float(v.mean()), float(v.std(ddof=1)) if v.size > 1 else 0.0


def _duration(seconds):
    """Hours, or minutes below an hour (a 0 h figure said nothing)."""
    return f'{seconds / 3600:,.0f} h' if seconds >= 3600 else f'{seconds / 60:.0f} min'


def report(out, folders, algorithms, cfg, stability, elapsed, workers, posture):
    from mtmb_ros.experiment import dataset, plots
    rows, curves, table = {}, {}, []
    n_eval, wall = 0, 0.0
    for a in algorithms:
        sums = [json.load(open(os.path.join(f, 'summary.json'))) for f in folders[a]]
        curves[NAMES[a]] = [s['curve'] for s in sums]
        solved = mean_std([s['tasks_solved_pct'] for s in sums])
        # Solutions per solved task is undefined for a replication that solved nothing: left out of the mean.
        with_solved = [s['solutions_per_solved_task'] for s in sums if s['tasks_solved']]
        sols = mean_std(with_solved) if with_solved else (float('nan'), float('nan'))
        rows[a] = {'tasks_solved_pct': solved, 'solutions_per_solved_task': sols, 'replications': len(sums),
                   'replications_with_a_solved_task': len(with_solved),
                   'solved_tasks': sorted({t['task'] for s in sums for t in s['per_task'] if t['solutions']}),
                   'evaluations': [s['evaluations'] for s in sums], 'tasks': sums[0]['tasks'],
                   'mean_episode_wall_time': mean_std([s['mean_episode_wall_time'] for s in sums])[0]}
        for s in sums:
            n_eval += s['evaluations']
            wall += s['evaluations'] * s['mean_episode_wall_time']
        p = PAPER.get(a)
        note = f' ({len(with_solved)} of {len(sums)} runs)' if len(with_solved) < len(sums) else ''
        table.append(f'| {NAMES[a]} | {solved[0]:.1f} +- {solved[1]:.1f} | {sols[0]:.2f} +- {sols[1]:.2f}{note} | '
                     + (f'{p[0]:.1f} +- {p[1]:.1f} | {p[2]:.1f} +- {p[3]:.1f} |' if p else '- | - |'))
    e0 = json.load(open(os.path.join(folders[algorithms[0]][0], 'summary.json')))
    episode = wall / n_eval if n_eval else 0.0
    full = PAPER_PROTOCOL['algorithms'] * PAPER_PROTOCOL['replications'] * PAPER_PROTOCOL['budget'] * episode
    lines = [
        f'# Comparison ({len(folders[algorithms[0]])} replications, {e0["tasks"]} tasks, '
        f'budget {e0["budget"]} = {e0["budget"] // e0["tasks"]} per task; family {e0["family"]})', '',
        '| algorithm | % tasks solved | solutions per solved task | paper: % solved | paper: solutions |',
        '| --- | --- | --- | --- | --- |', *table, '',
        f'Mean +- standard deviation over replications (seeds 1..R), same situations (situation seed '
        f'{e0["situation_seed"]}). Solutions per solved task: over the runs that solved a task. Tasks solved by at '
        f'least one run of any algorithm: {sorted({t for r in rows.values() for t in r["solved_tasks"]})} '
        f'(task 2 s: situation s, right hand; 2 s + 1: both hands). Paper: 200 tasks, 25,000 evaluations, '
        f'25 replications.', '',
        f'Evaluations: {n_eval}; wall time of the whole comparison: {elapsed / 60:.1f} min with {workers} '
        f'worker(s); mean episode wall time on a worker: {episode:.2f} s.',
        f'Extrapolated full protocol (4 algorithms x 25 replications x 25,000 episodes = 2.5 M episodes at '
        f'{episode:.2f} s): ' + ', '.join(f'{_duration(full / n)} on {n} cores' for n in (2, 32, 128, 512))
        + ' (one worker per core, episodes only).',
    ]
    if stability:
        lines += ['', f'Stability: {stability["fell_after_f_max"]} of {stability["solutions"]} distinct solutions '
                      f'({100 * stability["share_fell"]:.1f}%) fall between {cfg.scenario.max_time:g} s and '
                      f'{stability["stability_time"]:g} s (paper: 1 of 310).']
    text = '\n'.join(lines) + '\n'
    with open(os.path.join(out, 'comparison.md'), 'w') as f:
        f.write(text)
    with open(os.path.join(out, 'comparison.json'), 'w') as f:
        json.dump({'algorithms': rows, 'paper': PAPER, 'evaluations': n_eval, 'elapsed_s': elapsed,
                   'workers': workers, 'mean_episode_wall_time': episode, 'full_protocol_core_hours': full / 3600,
                   'stability': None if not stability else
                   {k: v for k, v in stability.items() if k != 'episodes'}}, f, indent=1)
    plots.plot_progress(curves, os.path.join(out, 'comparison.png'),
                        f'{e0["tasks"]} tasks, {len(folders[algorithms[0]])} replications')
    all_folders = [f for a in algorithms for f in folders[a]]
    n = dataset.export(all_folders, os.path.join(out, 'dataset.npz'), posture=posture and e0['family'] == 'talos',
                       config=cfg)
    print(text + f'\ndataset: {n} rows in {os.path.join(out, "dataset.npz")}\nresults: {out}', flush=True)


if __name__ == '__main__':
    sys.exit(main())
