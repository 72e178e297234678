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
  the paper's figures beside them; mtmb_ros/experiment/comparison.py), ``comparison.png`` (Fig. 2: median,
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

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.dirname(HERE))

from mtmb_ros import ros_env  # noqa: E402

ros_env.apply()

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


def choose_solutions(keys, sample, seed=0):
    """Return the solutions the stability check re-runs: all (``sample`` 0), or a seeded uniform sample.

    The paper re-ran 310 solutions; a sample keeps the check's cost bounded, and the same seed gives the same
    sample on every resume.
    """
    population = sorted(keys)
    if 0 < sample < len(population):
        import numpy as np
        keep = np.random.default_rng(seed).choice(len(population), size=sample, replace=False)
        population = [population[i] for i in sorted(keep)]
    return population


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


def _duration(seconds):
    """Hours, or minutes below an hour (a 0 h figure said nothing)."""
    return f'{seconds / 3600:,.0f} h' if seconds >= 3600 else f'{seconds / 60:.0f} min'


def git_commit():
    """Return the code's commit and whether the tree has uncommitted changes (None, None outside git)."""
    import subprocess
    root = os.path.dirname(HERE)
    try:
        sha = subprocess.run(['git', '-C', root, 'rev-parse', 'HEAD'], capture_output=True, text=True,
                             check=True).stdout.strip()
        dirty = bool(subprocess.run(['git', '-C', root, 'status', '--porcelain', '--untracked-files=no'],
                                    capture_output=True, text=True, check=True).stdout.strip())
    except (OSError, subprocess.CalledProcessError):
        return None, None
    return sha, dirty


def record_provenance(out, workers):
    """Append this run (commit, start time) to ``out/provenance.json``: a resumed comparison lists every run."""
    from mtmb_ros.experiment import results as res
    path = os.path.join(out, 'provenance.json')
    prov = res.read_json(path) if os.path.exists(path) else {'runs': []}
    sha, dirty = git_commit()
    prov['runs'].append({'commit': sha, 'dirty': dirty, 'workers': workers,
                         'started': time.strftime('%Y-%m-%dT%H:%M:%SZ', time.gmtime())})
    res.write_json(path, prov, indent=1)
    return prov


def record_elapsed(out, seconds):
    """Set this run's wall time so far in ``out/provenance.json`` (kept if the run is killed later)."""
    from mtmb_ros.experiment import results as res
    path = os.path.join(out, 'provenance.json')
    prov = res.read_json(path)
    prov['runs'][-1]['elapsed_s'] = round(seconds, 1)
    res.write_json(path, prov, indent=1)


def report(out, folders, algorithms, cfg, stability, workers, posture):
    """Write comparison.md / .json / .png and the dataset of ``folders``; return the comparison."""
    from mtmb_ros.experiment import comparison, dataset, plots
    from mtmb_ros.experiment import results as res
    cmp = comparison.compare({a: folders[a] for a in algorithms})
    sums = {a: [res.read_json(os.path.join(f, 'summary.json')) for f in folders[a]] for a in algorithms}
    n_eval = sum(s['evaluations'] for ss in sums.values() for s in ss)
    # Episodes simulated: evaluations less those taken from a sibling's log (reuse_episodes), which cost none.
    n_run = sum(s['evaluations'] - s.get('reused_episodes', 0) for ss in sums.values() for s in ss)
    wall = sum((s['evaluations'] - s.get('reused_episodes', 0)) * s['mean_episode_wall_time']
               for ss in sums.values() for s in ss)
    episode = wall / n_run if n_run else 0.0
    prov_path = os.path.join(out, 'provenance.json')
    runs = res.read_json(prov_path)['runs'] if os.path.exists(prov_path) else []
    commits = list(dict.fromkeys(r['commit'] for r in runs if r.get('commit')))
    elapsed = sum(r.get('elapsed_s', 0.0) for r in runs)
    workers = workers or (runs[-1].get('workers') if runs else None)
    statuses = {}
    for ss in sums.values():
        for s in ss:
            for k, v in s['statuses'].items():
                statuses[k] = statuses.get(k, 0) + v
    cmp.update({'default_rules': cfg.scenario.stop_rules, 'commit': commits[0] if commits else None,
                'commits': commits, 'stability': None if not stability else
                {k: v for k, v in stability.items() if k != 'episodes'},
                'episode_cost_s': episode, 'minutes': elapsed / 60, 'evaluations': n_eval,
                'episodes_simulated': n_run, 'workers': workers,
                'statuses': dict(sorted(statuses.items(), key=lambda kv: -kv[1])), 'paper': comparison.PAPER})
    full = PAPER_PROTOCOL['algorithms'] * PAPER_PROTOCOL['replications'] * PAPER_PROTOCOL['budget'] * episode
    solved_any = sorted({t for r in cmp['algorithms'].values() for t in r['solved_tasks']})
    reps = cmp['replications']
    lines = [
        f'# Comparison ({reps} replications, {cmp["tasks"]} tasks, budget {cmp["budget"]} = '
        f'{cmp["evaluations_per_task"]} per task; family {cmp["family"]}; stop rules {cmp["default_rules"]})', '',
        *comparison.table(cmp), '',
        f'Mean +- standard deviation; median [25%, 75%] over replications (seeds 1..R), same situations (situation '
        f'seed {cmp["situation_seed"]}). Solutions per solved task: over the runs that solved a task. p: two-sided '
        f'Mann-Whitney U test against {comparison.NAMES["mtmb"]}. Tasks solved by at least one run of any '
        f'algorithm: {solved_any} (task 2 s: situation s, right hand; 2 s + 1: both hands). Paper: 200 tasks, '
        f'25,000 evaluations, 25 replications.', '',
        comparison.conclusion(cmp), '',
        f'Evaluations: {n_eval} ({n_run} episodes simulated, the rest reused from a sibling experiment\'s log); '
        f'wall time of the whole comparison: {elapsed / 60:.1f} min with {workers} '
        f'worker(s); mean episode wall time on a worker: {episode:.2f} s. Statuses: '
        + ', '.join(f'{k} {v}' for k, v in cmp['statuses'].items()) + '.',
        f'Code: {", ".join(c[:7] for c in commits) or "unknown"}.',
        f'Extrapolated full protocol (4 algorithms x 25 replications x 25,000 episodes = 2.5 M episodes at '
        f'{episode:.2f} s): ' + ', '.join(f'{_duration(full / n)} on {n} cores' for n in (2, 32, 128, 512))
        + ' (one worker per core, episodes only).',
    ]
    if stability:
        of = stability.get('distinct_solutions', stability['solutions'])
        sampled = f' (a uniform sample of the {of} distinct solutions)' if of > stability['solutions'] else \
            ' distinct solutions'
        lines += ['', f'Stability: {stability["fell_after_f_max"]} of {stability["solutions"]}{sampled} '
                      f'({100 * stability["share_fell"]:.1f}%) fall between {cfg.scenario.max_time:g} s and '
                      f'{stability["stability_time"]:g} s (paper: 1 of 310).']
    text = '\n'.join(lines) + '\n'
    with open(os.path.join(out, 'comparison.md'), 'w') as f:
        f.write(text)
    res.write_json(os.path.join(out, 'comparison.json'), cmp, indent=1)
    curves = {comparison.NAMES[a]: [s['curve'] for s in sums[a]] for a in algorithms}
    plots.plot_progress(curves, os.path.join(out, 'comparison.png'),
                        f'{cmp["tasks"]} tasks, {cmp["evaluations_per_task"]} evaluations per task, {reps} '
                        f'replications')
    all_folders = [f for a in algorithms for f in folders[a]]
    n = dataset.export(all_folders, os.path.join(out, 'dataset.npz'), posture=posture and cmp['family'] == 'talos',
                       config=cfg)
    print(text + f'\ndataset: {n} rows in {os.path.join(out, "dataset.npz")}\nresults: {out}', flush=True)
    return cmp


PUBLISHED = ('comparison.json', 'comparison.md', 'comparison.png', 'stability.json', 'provenance.json')


def publish(out, folders, algorithms, target):
    """Copy the small outputs into ``target``; return their total size in bytes.

    The report, the plot, the stability check, the provenance, and per experiment its summary.json and its
    log gzipped (evaluations.jsonl.gz).
    """
    import gzip
    import shutil
    os.makedirs(target, exist_ok=True)
    for name in PUBLISHED:
        if os.path.exists(os.path.join(out, name)):
            shutil.copyfile(os.path.join(out, name), os.path.join(target, name))
    for a in algorithms:
        for folder in folders[a]:
            dst = os.path.join(target, os.path.basename(folder))
            os.makedirs(dst, exist_ok=True)
            shutil.copyfile(os.path.join(folder, 'summary.json'), os.path.join(dst, 'summary.json'))
            with open(os.path.join(folder, 'evaluations.jsonl'), 'rb') as src, \
                    gzip.GzipFile(os.path.join(dst, 'evaluations.jsonl.gz'), 'wb', compresslevel=9, mtime=0) as gz:
                shutil.copyfileobj(src, gz)
    total = sum(os.path.getsize(os.path.join(d, f)) for d, _, fs in os.walk(target) for f in fs)
    print(f'published: {target} ({total / 1e6:.2f} MB)', flush=True)
    return total


if __name__ == '__main__':
    sys.exit(main())
