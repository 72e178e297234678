"""What bench/reproduce.py writes about its comparison: the report, the published copy and the provenance.

The bench runs the experiments and the stability check through the ROS nodes; everything here reads and writes
its folder only (no ROS): :func:`report` (``comparison.md`` / ``.json`` / ``.png`` and the dataset),
:func:`publish` (the small outputs, for the repository), :func:`record_provenance` / :func:`record_elapsed`
(``provenance.json``: the commit and wall time of every run that worked on the folder) and
:func:`choose_solutions` (which solutions the stability check re-runs).
"""

import gzip
import os
import shutil
import subprocess
import time
from typing import Any, Dict, Iterable, List, Mapping, NotRequired, Optional, Sequence, Tuple, TypedDict

import numpy as np

from mtmb_ros.config import Config
from mtmb_ros.experiment import dataset, plots
from mtmb_ros.experiment import results as res
from mtmb_ros.experiment.summary import Summary
from . import stats as comparison

#: The paper's protocol, for the extrapolated wall time.
PAPER_PROTOCOL = {'algorithms': 4, 'replications': 25, 'budget': 25000}
#: The outputs of the folder that :func:`publish` copies (besides each experiment's summary and log).
PUBLISHED = ('comparison.json', 'comparison.md', 'comparison.png', 'stability.json', 'provenance.json')
#: The source tree whose commit the provenance records.
ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


class ReproductionRun(TypedDict):
    """A run of bench/reproduce.py on the folder (``elapsed_s`` once recorded; ``note`` written by hand)."""

    commit: Optional[str]
    dirty: Optional[bool]
    workers: int
    started: str
    elapsed_s: NotRequired[float]
    note: NotRequired[str]


class ReproductionProvenance(TypedDict):
    """``provenance.json`` of bench/reproduce.py's folder: every run that worked on it."""

    runs: List[ReproductionRun]


class StabilityRun(TypedDict):
    """A solution of the stability check re-run with the longer timeout."""

    situation: int
    hands: str
    command: List[float]
    fitness: float
    status: str


class Stability(TypedDict):
    """``stability.json`` of bench/reproduce.py: the solutions re-run with a longer timeout, and the falls.

    ``distinct_solutions`` is absent from older files; the report's copy leaves the episodes out.
    """

    stability_time: float
    distinct_solutions: NotRequired[int]
    solutions: int
    fell_after_f_max: int
    share_fell: float
    statuses_of_falls: List[str]
    episodes: NotRequired[List[StabilityRun]]


class ReproductionComparison(comparison.Comparison):
    """``comparison.json`` of bench/reproduce.py: the comparison, the code, the stability check and the cost."""

    default_rules: str
    commit: Optional[str]
    commits: List[str]
    stability: Optional[Stability]
    episode_cost_s: float
    minutes: float
    evaluations: int
    episodes_simulated: int
    workers: Optional[int]
    statuses: Dict[str, int]
    paper: Dict[str, Tuple[float, float, float, float]]


def choose_solutions(keys: Iterable[Tuple[Any, ...]], sample: int, seed: int = 0) -> List[Tuple[Any, ...]]:
    """Return the solutions the stability check re-runs: all (``sample`` 0), or a seeded uniform sample.

    The paper re-ran 310 solutions; a sample keeps the check's cost bounded, and the same seed gives the same
    sample on every resume.
    """
    population = sorted(keys)
    if 0 < sample < len(population):
        keep = np.random.default_rng(seed).choice(len(population), size=sample, replace=False)
        population = [population[i] for i in sorted(keep)]
    return population


def _duration(seconds: float) -> str:
    """Return ``seconds`` in hours, or in minutes below an hour (a 0 h figure said nothing)."""
    return f'{seconds / 3600:,.0f} h' if seconds >= 3600 else f'{seconds / 60:.0f} min'


def git_commit(root: str = ROOT) -> Tuple[Optional[str], Optional[bool]]:
    """Return the code's commit and whether the tree has uncommitted changes (None, None outside git)."""
    try:
        sha = subprocess.run(['git', '-C', root, 'rev-parse', 'HEAD'], capture_output=True, text=True,
                             check=True).stdout.strip()
        dirty = bool(subprocess.run(['git', '-C', root, 'status', '--porcelain', '--untracked-files=no'],
                                    capture_output=True, text=True, check=True).stdout.strip())
    except (OSError, subprocess.CalledProcessError):
        return None, None
    return sha, dirty


def record_provenance(out: str, workers: int) -> ReproductionProvenance:
    """Append this run (commit, start time) to ``out/provenance.json``: a resumed comparison lists every run."""
    path = os.path.join(out, 'provenance.json')
    prov: ReproductionProvenance = res.read_json(path) if os.path.exists(path) else {'runs': []}
    sha, dirty = git_commit()
    prov['runs'].append({'commit': sha, 'dirty': dirty, 'workers': workers,
                         'started': time.strftime('%Y-%m-%dT%H:%M:%SZ', time.gmtime())})
    res.write_json(path, prov, indent=1)
    return prov


def record_elapsed(out: str, seconds: float) -> None:
    """Set this run's wall time so far in ``out/provenance.json`` (kept if the run is killed later)."""
    path = os.path.join(out, 'provenance.json')
    prov: ReproductionProvenance = res.read_json(path)
    prov['runs'][-1]['elapsed_s'] = round(seconds, 1)
    res.write_json(path, prov, indent=1)


def report(out: str, folders: Mapping[str, Sequence[str]], algorithms: Sequence[str], cfg: Config,
           stability: Optional[Stability], workers: Optional[int], posture: bool) -> ReproductionComparison:
    """Write comparison.md / .json / .png and the dataset of ``folders``; return the comparison."""
    compared = comparison.compare({a: folders[a] for a in algorithms})
    sums: Dict[str, List[Summary]] = {a: [res.read_json(os.path.join(f, 'summary.json')) for f in folders[a]]
                                      for a in algorithms}
    n_eval = sum(s['evaluations'] for ss in sums.values() for s in ss)
    # Episodes simulated: evaluations less those taken from a sibling's log (reuse_episodes), which cost none.
    n_run = sum(s['evaluations'] - s.get('reused_episodes', 0) for ss in sums.values() for s in ss)
    wall = sum((s['evaluations'] - s.get('reused_episodes', 0)) * s['mean_episode_wall_time']
               for ss in sums.values() for s in ss)
    episode = wall / n_run if n_run else 0.0
    prov_path = os.path.join(out, 'provenance.json')
    runs: List[ReproductionRun] = res.read_json(prov_path)['runs'] if os.path.exists(prov_path) else []
    commits = list(dict.fromkeys(c for c in (r.get('commit') for r in runs) if c))
    elapsed = sum(r.get('elapsed_s', 0.0) for r in runs)
    workers = workers or (runs[-1].get('workers') if runs else None)
    statuses: Dict[str, int] = {}
    for ss in sums.values():
        for s in ss:
            for k, v in s['statuses'].items():
                statuses[k] = statuses.get(k, 0) + v
    kept: Optional[Stability] = None
    if stability:
        kept = stability.copy()
        kept.pop('episodes', None)
    cmp: ReproductionComparison = {
        **compared, 'default_rules': cfg.scenario.stop_rules, 'commit': commits[0] if commits else None,
        'commits': commits, 'stability': kept, 'episode_cost_s': episode, 'minutes': elapsed / 60,
        'evaluations': n_eval, 'episodes_simulated': n_run, 'workers': workers,
        'statuses': dict(sorted(statuses.items(), key=lambda kv: -kv[1])), 'paper': comparison.PAPER}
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


def publish(out: str, folders: Mapping[str, Sequence[str]], algorithms: Sequence[str], target: str) -> int:
    """Copy the small outputs into ``target``; return their total size in bytes.

    The report, the plot, the stability check, the provenance, and per experiment its summary.json and its
    log gzipped (evaluations.jsonl.gz).
    """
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
