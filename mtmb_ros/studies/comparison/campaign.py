"""A comparison campaign: every (algorithm, rule set, replication) one experiment folder, run in-process.

The paper's comparison at scale (``bench/comparison.py``, ``config/comparison.yaml``): per stop-rule set of
``compare.rule_sets``, each algorithm label of ``compare.algorithms`` is run ``compare.runs[label]`` times
(default ``compare.replications``), seeds 1..R. A label is an algorithm or a variant (:data:`VARIANTS`:
``grid_paper`` is grid search with the paper's literal grids). The layout::

    <out>/campaign.json            the configuration, the situations and the plan, fixed at creation
    <out>/<rule set>/<label>-r<k>  one experiment folder (the optimizer's format: log, summary, archives)

Each experiment runs the paper's sequential loop (:func:`runner.run_serial`) in one process of a pool; a pool
runs several experiments at once. Random and grid search ask the same commands whatever the results
(:data:`SHARED`): one job simulates each of their episodes once, past every self-collision event
(``Evaluator.evaluate(all_rules=True)``), and records each rule set's outcome in that rule set's folder (the
rows of every rule set but the first are marked ``reused``). The situations are drawn once for the campaign,
rejected if a self-collision rule of the campaign would reject their pre-fault run, so that every rule set
runs the same situations. Everything resumes: a folder replays its log (``runner.Experiment``), a finished one
is skipped, the situations and the configuration are read back from ``campaign.json``.
"""

from dataclasses import dataclass, replace
import json
import os
import time
from typing import Any, Callable, Dict, List, Mapping, Optional, Sequence, Set, Tuple, TYPE_CHECKING

import numpy as np

from mtmb_ros.config import (COMPARE_VARIANTS as VARIANTS, CompareConfig, Config, config_from_dict, merge, NEUTRAL,
                             raw_config, read_mapping)
from mtmb_ros.experiment import results as res
from mtmb_ros.experiment.situations import FolderSituation
from mtmb_ros.qd.space import Task
from mtmb_ros.scenario.result import EpisodeResult
from mtmb_ros.scenario.situation import SituationMeta
from .documents import CampaignJson, Estimate, JobResult, Provenance

if TYPE_CHECKING:
    from mtmb_ros.experiment.runner import Experiment
    from mtmb_ros.scenario.episode import Evaluator

#: Algorithms whose commands do not depend on the results: one simulation serves every rule set.
SHARED = ('random', 'grid')
CAMPAIGN = 'campaign.json'
PROVENANCE = 'provenance.json'
SIMULATED = 'in-process'
MAX_EPISODE_S = 60.0    # s of wall time; a longer logged episode spanned a pause (left out of the cost)
#: Epoch seconds after which a pool process stops its experiment at the next episode (bench --hours).
STOP_AT: Optional[float] = None
#: ``evaluate(task, command, genome) -> {rule set: EpisodeResult}``: one episode's outcome under each rule set.
EvaluateRules = Callable[[Task, Sequence[float], np.ndarray], Dict[str, EpisodeResult]]


@dataclass(frozen=True)
class Job:
    """One replication of one label: one folder per rule set it records (several for a shared algorithm)."""

    label: str
    rules: Tuple[str, ...]
    replication: int

    @property
    def algorithm(self) -> str:
        return VARIANTS.get(self.label, (self.label, {}))[0]

    def folders(self, out: str) -> List[str]:
        return [folder(out, r, self.label, self.replication) for r in self.rules]

    def name(self) -> str:
        return f"{self.label}-r{self.replication} [{', '.join(self.rules)}]"


def folder(out: str, rule: str, label: str, replication: int) -> str:
    return os.path.join(out, rule, f'{label}-r{replication}')


def settings(camp: CampaignJson) -> Config:
    """Return the campaign's configuration (``campaign.json``'s ``config``), validated."""
    return config_from_dict(camp['config'])


def runs_of(compare: CompareConfig, label: str) -> int:
    """Replications of ``label``: ``compare.runs[label]``, else ``compare.replications``."""
    return int(compare.runs.get(label, compare.replications))


def rule_sets_of(cfg: Config) -> List[str]:
    """``compare.rule_sets``, or the scenario's own stop rules when it is empty."""
    return list(cfg.compare.rule_sets or [cfg.scenario.stop_rules])


def plan(cfg: Config) -> List[Job]:
    """Every job of the campaign: rule set by rule set, in each the first replication of every label first.

    A shared job (random, grid) records every rule set and runs in the first one's pass; so the comparison of
    the first rule set is complete before the others' experiments start.
    """
    compare = cfg.compare
    rules = tuple(rule_sets_of(cfg))
    labels = list(compare.algorithms)
    jobs = []
    for rule in rules:
        for k in range(max(runs_of(compare, a) for a in labels)):
            for a in labels:
                if k >= runs_of(compare, a):
                    continue
                if VARIANTS.get(a, (a,))[0] not in SHARED:
                    jobs.append(Job(a, (rule,), k))
                elif rule == rules[0]:
                    jobs.append(Job(a, rules, k))
    return jobs


def experiment_config(cfg: Config, job: Job, rule: str) -> Config:
    """Return the whole configuration of ``job``'s experiment under ``rule`` (seed: replication + 1)."""
    alg, params = VARIANTS.get(job.label, (job.label, {}))
    over = {'experiment': {'algorithm': alg, 'seed': job.replication + 1}, 'scenario': {'stop_rules': rule}}
    if params:
        over['algorithms'] = {alg: params}
    return config_from_dict(merge(cfg.raw, over))


def is_done(path: str) -> bool:
    summary = os.path.join(path, 'summary.json')
    return os.path.exists(summary) and res.read_json(summary).get('state') == 'done'


# -- the campaign's file -------------------------------------------------------------------------------------
def create_or_load(out: str, config_path: Optional[str], overrides: Optional[Mapping[str, Any]] = None
                   ) -> CampaignJson:
    """Return ``campaign.json`` of ``out``: read back, or written from the configuration (situations empty).

    ``requested`` is what the file and ``overrides`` say; ``config`` the whole configuration at creation. A
    campaign keeps it: a later change of the defaults does not change the episodes of a resumed one (a setting
    added later takes its :data:`~mtmb_ros.config.NEUTRAL` value, the behaviour from before it). Another
    request for an existing folder is an error; ``config_path`` None with no overrides reads it back as it is.
    """
    requested = merge(read_mapping(config_path) if config_path else {}, overrides or {})
    path = os.path.join(out, CAMPAIGN)
    if os.path.exists(path):
        camp: CampaignJson = res.read_json(path)
        if (config_path or overrides) and camp['requested'] != json.loads(json.dumps(requested)):
            raise ValueError(f'{out} holds a campaign of another configuration (compare {path}); use another '
                             f'--out, or the configuration it was created with')
        for (sec, key), value in NEUTRAL.items():
            camp['config'].setdefault(sec, {}).setdefault(key, value)
        return camp
    raw = raw_config(config_path, overrides)
    for rule in rule_sets_of(config_from_dict(raw)):        # validated, and under each rule set
        config_from_dict(merge(raw, {'scenario': {'stop_rules': rule}}))
    camp = {'requested': requested, 'config': raw, 'situations': [], 'created': _now()}
    os.makedirs(out, exist_ok=True)
    res.write_json(path, camp, indent=1)
    return camp


def save(out: str, camp: CampaignJson) -> None:
    res.write_json(os.path.join(out, CAMPAIGN), camp, indent=1)


def ensure_situations(out: str, camp: CampaignJson, imap: Any = map) -> CampaignJson:
    """Draw the campaign's situations that ``campaign.json`` does not hold yet (``imap`` may be a pool's)."""
    cfg = settings(camp)
    n = cfg.experiment.situations
    if len(camp['situations']) >= n:
        return camp
    if cfg.experiment.family == 'analytic':
        from mtmb_ros.experiment.situations import analytic_meta
        camp['situations'] = list(analytic_meta(cfg))
    else:
        start = len(camp['situations'])
        camp['situations'] = camp['situations'] + list(imap(draw_situation, [(cfg, i) for i in range(start, n)]))
    save(out, camp)
    return camp


def record_run(out: str, jobs: int, size: Optional[Estimate] = None) -> Provenance:
    """Append this run (commit, start, processes, the :func:`estimate` at its start) to ``provenance.json``."""
    from .reproduction import git_commit
    path = os.path.join(out, PROVENANCE)
    prov: Provenance = res.read_json(path) if os.path.exists(path) else {'runs': []}
    sha, dirty = git_commit()
    prov['runs'].append({'commit': sha, 'dirty': dirty, 'processes': jobs, 'started': _now(), 'elapsed_s': 0.0,
                         'estimate_at_start': size})
    res.write_json(path, prov, indent=1)
    return prov


def planned_episodes(cfg: Config, job: Job) -> int:
    """Return the episodes ``job`` simulates: its algorithm's planned evaluations (a grid may plan fewer)."""
    from mtmb_ros.qd import make_algorithm
    from mtmb_ros.qd.space import make_tasks
    c = experiment_config(cfg, job, job.rules[0])
    e = c.experiment
    alg = make_algorithm(e.algorithm, make_tasks(e.situations, e.hands), e.budget, e.seed, c.scenario.max_time,
                         c.algorithm_params(), c.variation)
    return int(alg.budget)


def estimate(out: str, cfg: Config, processes: int) -> Estimate:
    """Return the campaign's size and, from the episodes simulated so far, its cost (mean s, hours left)."""
    planned = {j.name(): planned_episodes(cfg, j) for j in plan(cfg)}
    walls: List[float] = []
    left = 0
    for j in plan(cfg):
        rows = res.read_log(os.path.join(j.folders(out)[0], res.LOG))
        # An episode that spans a pause of the run (SIGSTOP, a suspended machine) is no episode cost.
        walls += [r['wall_time'] for f in j.folders(out) for r in res.read_log(os.path.join(f, res.LOG))
                  if r.get('worker') == SIMULATED and r['wall_time'] < MAX_EPISODE_S]
        left += max(0, planned[j.name()] - len(rows))
    mean = float(np.mean(walls)) if walls else None
    return {'planned_episodes': sum(planned.values()), 'episodes_left': left, 'simulated': len(walls),
            'mean_episode_s': mean, 'hours_left': None if mean is None else left * mean / processes / 3600,
            'processes': processes}


def record_elapsed(out: str, prov: Provenance, seconds: float) -> None:
    """Set this run's wall time so far (kept when the run is killed later)."""
    prov['runs'][-1]['elapsed_s'] = round(seconds, 1)
    res.write_json(os.path.join(out, PROVENANCE), prov, indent=1)


def _now() -> str:
    return time.strftime('%Y-%m-%dT%H:%M:%SZ', time.gmtime())


# -- the work of one pool process ------------------------------------------------------------------------------
_EVALUATORS: Dict[Tuple[str, Optional[str]], 'Evaluator'] = {}


def _evaluator(cfg: Config, rule: Optional[str]) -> 'Evaluator':
    """Return this process's Evaluator of ``rule`` (None: the all-rules one) for the campaign's configuration."""
    from mtmb_ros.scenario.episode import Evaluator
    key = (json.dumps(cfg.raw, sort_keys=True, default=str), rule)
    if key not in _EVALUATORS:
        base = rule or rule_sets_of(cfg)[0]
        ev_cfg = config_from_dict(merge(cfg.raw, {'scenario': {'stop_rules': base}}))
        # The all-rules one watches the campaign's rule sets only (a robot-mesh pass only if it is one of them).
        _EVALUATORS[key] = Evaluator(ev_cfg, all_rules=tuple(rule_sets_of(cfg)) if rule is None else False)
    return _EVALUATORS[key]


def talos_meta(d: FolderSituation) -> SituationMeta:
    """Return a campaign's situation as a Talos situation's parameters; ``ValueError`` for an analytic one."""
    if 'family' in d:
        raise ValueError(f'situation {d["id"]} is of the {d["family"]} family, not a Talos situation')
    return d


def draw_situation(args: Tuple[Config, int]) -> SituationMeta:
    """Situation ``i`` of the campaign's seed: the first draw no rule set of the campaign rejects before the fault."""
    from mtmb_ros.scenario.situation import draw_situation as draw
    cfg, i = args
    ev = _evaluator(cfg, None)
    sc, seed = ev.cfg.scenario, cfg.experiment.situation_seed
    rules = set(rule_sets_of(cfg))
    rng = np.random.default_rng(np.random.SeedSequence([int(seed), int(i)]))
    for d in range(sc.max_draws):
        s = draw(rng, sc, int(i), int(seed))
        s.draws = d + 1
        if ev.prepare(s) is None and not rules & set(s.prefault or {}):
            return s.describe()
    raise RuntimeError(f'situation {i}: {sc.max_draws} draws were all rejected')


def run_job(args: Tuple[str, CampaignJson, Job]) -> JobResult:
    """Run (or resume) ``job`` to its end in this process; return its name, episodes simulated and minutes."""
    from mtmb_ros.experiment import runner
    out, camp, job = args
    t0 = time.perf_counter()
    cfg = settings(camp)
    cfgs = {r: experiment_config(cfg, job, r) for r in job.rules}
    exps = {r: runner.Experiment(f, cfgs[r], camp['situations']) for r, f in zip(job.rules, job.folders(out))}
    ran = sum(e.evaluations for e in exps.values())
    try:
        simulated = _run(exps, job.rules, episode_function(cfg, camp['situations'], job.rules))
    finally:
        for exp in exps.values():
            exp.finish(plots=False)
    state = 'done' if all(e.done for e in exps.values()) else 'stopped'
    return {'job': job.name(), 'state': state, 'evaluations': sum(e.evaluations for e in exps.values()) - ran,
            'simulated': simulated, 'minutes': (time.perf_counter() - t0) / 60}


def episode_function(cfg: Config, meta: Sequence[FolderSituation], rules: Sequence[str]) -> EvaluateRules:
    """Return ``evaluate(task, command, genome) -> {rule set: EpisodeResult}`` for the rule sets of a job.

    Talos: one rule set's episode, or (several) the all-rules episode's outcome per rule set, on this process's
    evaluator. The analytic family (tests) has no stop rules: the same result for every rule set.
    """
    rules = list(rules)
    if cfg.experiment.family == 'analytic':
        from mtmb_ros.experiment import evaluators
        analytic = evaluators.analytic_evaluator(evaluators.analytic_family(cfg))

        def evaluate_analytic(task: Task, command: Sequence[float], genome: np.ndarray) -> Dict[str, EpisodeResult]:
            r = analytic(task, command, genome)
            return {rule: r for rule in rules}
        return evaluate_analytic
    from mtmb_ros.scenario.situation import situation_from_dict
    all_rules = len(rules) > 1
    ev = _evaluator(cfg, None if all_rules else rules[0])
    core = [situation_from_dict(talos_meta(d), ev.cfg.scenario) for d in meta]    # prepared at their first episode

    def evaluate(task: Task, command: Sequence[float], genome: np.ndarray) -> Dict[str, EpisodeResult]:
        r = ev.evaluate(core[task.situation], task.hands, command, all_rules=all_rules)
        if not all_rules:
            return {rules[0]: r}
        return {rule: r.for_rule(rule) for rule in rules}
    return evaluate


def _run(exps: Dict[str, 'Experiment'], rules: Sequence[str], evaluate: EvaluateRules) -> int:
    """Drive the experiments of a job together; return the episodes simulated.

    One experiment: the paper's sequential loop. Several (a shared job): they ask the same commands, and trail
    each other by one ask at most (after a resume too), so the latest episode serves each of them; its first
    use is the simulated row, the others are ``reused`` (wall time 0).
    """
    from mtmb_ros.experiment.runner import REUSED
    last_key: Optional[Tuple[int, str, Tuple[float, ...]]] = None
    last: Dict[str, EpisodeResult] = {}         # the latest episode's result per rule set
    served: Set[str] = set()                    # the folders that took it
    simulated = 0
    while True:
        todo = [r for r in rules if not exps[r].done]
        if not todo or (STOP_AT is not None and time.time() >= STOP_AT):
            return simulated
        rule = min(todo, key=lambda r: (exps[r].evaluations, rules.index(r)))
        exp = exps[rule]
        a = exp.next_ask()
        if a is None:
            return simulated
        task = exp.task_of(a)
        key = (task.situation, task.hands, tuple(float(c) for c in exp.command_of(a)))
        # Another rule set's folder may take the latest episode; a folder never takes one twice.
        fresh = key != last_key or rule in served
        if fresh:
            last_key, last, served = key, evaluate(task, key[2], a.genome), set()
            simulated += 1
        served.add(rule)
        result = last[rule]
        if not fresh:
            result = replace(result, wall_time=0.0)
        exp.record(a, result, SIMULATED if fresh else REUSED)
