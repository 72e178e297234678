"""One experiment: an algorithm asked and told over any evaluator, logged, checkpointed and resumable.

:class:`Experiment` owns the algorithm, the archive and the results folder. A driver calls
:meth:`Experiment.next_ask` for every idle evaluator, runs the ask (in-process, or on a ROS worker) and hands
the result to :meth:`Experiment.record`. With one evaluator this is the paper's sequential loop; with several
the driver asks ahead (one ask per idle worker), an asynchronous steady state.

Resume: every log line records ``asked``, how many asks the algorithm had made when that result was told.
Starting again on the same folder rebuilds the algorithm from its seed and replays the log: it makes the
asks again up to each line's ``asked`` and tells the logged result, which reproduces the archive and the
generator's state exactly (an ask that does not match the log raises: the folder holds another
configuration). Asks that were running when the process died are run again first; each logged result was
counted once, and nothing else was.
"""

import collections
import os
import time
from typing import Any, Callable, Counter, Deque, Dict, List, Mapping, Optional, Sequence, Tuple, TYPE_CHECKING

import numpy as np

from mtmb_ros.qd import make_algorithm
from mtmb_ros.qd.base import Ask, Outcome, parents_to_list
from mtmb_ros.qd.metrics import cells_per_hand, progress_row, summarize
from mtmb_ros.qd.space import CommandSpace, make_tasks, Task
from mtmb_ros.scenario.result import WORKER_TIMEOUT
from . import results as res

if TYPE_CHECKING:
    from mtmb_ros.config import Config
    from mtmb_ros.qd.analytic import AnalyticFamily

REUSED = 'reused'     # the worker of a log row taken from a sibling experiment's log (reuse_episodes)
# Config sections that do not change an episode's result (the algorithm, its budget, the launcher, the report).
NOT_EPISODE = ('experiment', 'algorithms', 'variation', 'launch', 'compare')
STATE_RUNNING, STATE_DONE, STATE_STOPPED = 'running', 'done', 'stopped'
# The keys of the experiment that a resumed folder must share with the new request.
IDENTITY = ('algorithm', 'budget', 'situations', 'situation_seed', 'seed', 'hands', 'family')
EpisodeKey = Tuple[int, str, Tuple[float, ...]]      # (situation, hands, command), see sibling_episodes
Evaluate = Callable[[Task, Sequence[float], np.ndarray], Dict[str, Any]]     # evaluate(task, command, genome)


def experiment_identity(cfg: 'Config') -> Dict[str, Any]:
    """Return what must match to resume a folder: experiment keys, algorithm parameters, variation."""
    e = cfg.experiment
    ident = {k: (list(v) if isinstance(v, tuple) else v) for k, v in ((k, getattr(e, k)) for k in IDENTITY)}
    ident['algorithm_params'] = cfg.algorithm_params()
    ident['variation'] = dict(cfg.raw.get('variation') or {})
    return ident


def folder_files(cfg: 'Config') -> Dict[str, Any]:
    """Return the files that make a folder this experiment's: config.yaml (as run) and identity.json."""
    ident = experiment_identity(cfg)
    snapshot = dict(cfg.raw)
    snapshot['experiment'] = {**dict(cfg.raw.get('experiment') or {}), **ident}
    snapshot['experiment'].pop('algorithm_params', None)
    snapshot['experiment'].pop('variation', None)
    return {'config.yaml': snapshot, res.IDENTITY: ident}


def check_identity(folder: str, cfg: 'Config') -> None:
    """Raise ValueError unless ``folder``'s identity.json is the experiment of ``cfg`` (the one to resume)."""
    ident = experiment_identity(cfg)
    path = os.path.join(folder, res.IDENTITY)
    try:
        old = res.read_json(path)
    except (OSError, ValueError) as e:
        raise ValueError(f'{path}: unreadable ({e})') from None
    if not isinstance(old, dict):
        raise ValueError(f'{path}: expected a JSON object, got {type(old).__name__}')
    diff = sorted(k for k in set(old) | set(ident) if old.get(k) != ident.get(k))
    if diff:
        raise ValueError(f'{folder} holds another experiment (differs in {", ".join(diff)}); '
                         f'use a new results_dir or the same settings to resume')


class Experiment:
    """An experiment in ``folder`` (created, or resumed when it already has a log)."""

    def __init__(self, folder: str, cfg: 'Config', situations_meta: Sequence[Mapping[str, Any]] = (),
                 clock: Callable[[], float] = time.time) -> None:
        self.folder, self.cfg, self.clock = folder, cfg, clock
        e = self.spec = cfg.experiment
        sc = cfg.scenario
        self.tasks = make_tasks(e.situations, e.hands)
        self.space = CommandSpace(sc.command_x, sc.command_z)
        self.f_max = sc.max_time
        per_hand = cells_per_hand(sc.command_x, sc.command_z, sc.cell_size)
        self.n_cells = {'right': per_hand, 'both': per_hand ** 2}
        self.alg = make_algorithm(e.algorithm, self.tasks, e.budget, e.seed, self.f_max, cfg.algorithm_params(),
                                  cfg.variation)
        self._check_or_write_config(situations_meta)
        self.pending: Dict[int, Ask] = {}     # ask id -> Ask, asked and not yet told
        self.retry: Deque[Ask] = collections.deque()      # asks to run (again) before asking anew
        self.attempts: Counter[int] = collections.Counter()
        self.statuses: Counter[str] = collections.Counter()
        self.curve: List[Dict[str, Any]] = []
        self.curve_every = max(1, self.alg.budget // e.curve_points)
        self.evaluations = 0
        self.wall_time_sum = 0.0
        self.reused = 0
        self.log = res.EvalLog(os.path.join(folder, res.LOG))     # the writer's lock first: then replay
        try:
            self.resumed = self._replay(res.read_log(os.path.join(folder, res.LOG)))
            self.known: Dict[EpisodeKey, Dict[str, Any]] = sibling_episodes(folder) if e.reuse_episodes else {}
        except BaseException:
            self.log.close()
            raise
        self.t_start, self.n_start = self.clock(), self.evaluations
        self.since_checkpoint, self.last_checkpoint = 0, 0.0

    # -- folder ------------------------------------------------------------------------------------------
    def _check_or_write_config(self, situations_meta: Sequence[Mapping[str, Any]]) -> None:
        """Check the identity of an existing folder, or write config.yaml and identity.json into a new one."""
        if os.path.exists(os.path.join(self.folder, res.IDENTITY)):
            check_identity(self.folder, self.cfg)
        else:
            os.makedirs(os.path.join(self.folder, 'plots'), exist_ok=True)
            for name, obj in folder_files(self.cfg).items():
                (res.write_yaml if name.endswith('.yaml') else res.write_json)(os.path.join(self.folder, name), obj)
        os.makedirs(os.path.join(self.folder, 'plots'), exist_ok=True)
        sits = os.path.join(self.folder, 'situations.json')
        if not os.path.exists(sits):
            res.write_json(sits, list(situations_meta))

    def _replay(self, rows: Sequence[Mapping[str, Any]]) -> int:
        alg = self.alg
        for row in rows:
            while alg.asked < row['asked']:
                a = alg.ask()
                if a is None:
                    raise ValueError(f'{self.folder}: the log asks more than the algorithm proposes')
                self.pending[a.id] = a
            a = self.pending.pop(row['ask'], None)
            if (a is None or a.task != row['task'] or not np.allclose(a.genome, row['genome'], atol=1e-12)
                    or row.get('parents', parents_to_list(a.parents)) != parents_to_list(a.parents)):
                raise ValueError(f'{self.folder}: evaluation {row["n"]} does not match the algorithm replayed '
                                 f'from its seed (the folder holds another configuration or code version)')
            self._tell(a, row)
        self.retry.extend(self.pending[k] for k in sorted(self.pending))
        return len(rows)

    # -- the loop ---------------------------------------------------------------------------------------
    def next_ask(self) -> Optional[Ask]:
        """Return the next ask to run: a re-run first, then a new one; None when there is nothing to run now.

        With ``reuse_episodes``, an ask whose episode a sibling experiment already ran is recorded from that
        log at once and the next one is considered.
        """
        while True:
            a = self._next_ask()
            if a is None:
                return None
            known = self.known.get(_episode_key(self.tasks[a.task], self.command_of(a)))
            if known is None:
                return a
            self.record(a, known, REUSED)
            if self.done:
                return None

    def _next_ask(self) -> Optional[Ask]:
        a: Optional[Ask]
        if self.retry:
            a = self.retry.popleft()
        else:
            a = self.alg.ask()
            if a is None:
                return None
        self.pending[a.id] = a
        return a

    def release(self, ask: Ask) -> None:
        """Take back a running ask that was not evaluated (its worker left): it is the next to run."""
        if self.pending.pop(ask.id, None) is not None:
            self.retry.appendleft(ask)

    def task_of(self, ask: Ask) -> Task:
        return self.tasks[ask.task]

    def command_of(self, ask: Ask) -> Tuple[float, ...]:
        """Return the command of ``ask`` on its task, in wall units."""
        return self.space.command(ask.genome, self.tasks[ask.task])

    @property
    def done(self) -> bool:
        """All of the algorithm's evaluations are told."""
        return self.alg.told >= self.alg.budget

    @property
    def running(self) -> int:
        return len(self.pending)

    def record(self, ask: Ask, result: Mapping[str, Any], worker: str = '') -> Optional[Dict[str, Any]]:
        """Tell the result of ``ask`` (a dict, see EpisodeResult.to_dict); return the log row or None.

        A ``worker_timeout`` (the worker was lost, not the robot) puts the ask back to be run again, up to
        ``worker_retries`` times; then it is recorded like any other status.
        """
        if ask.id not in self.pending:
            raise ValueError(f'ask {ask.id} is not running')
        if result.get('status') == WORKER_TIMEOUT and self.attempts[ask.id] < self.spec.worker_retries:
            self.attempts[ask.id] += 1
            del self.pending[ask.id]
            self.retry.appendleft(ask)
            return None
        del self.pending[ask.id]
        task = self.tasks[ask.task]
        row = {'n': self.evaluations + 1, 'ask': ask.id, 'asked': self.alg.asked, 'task': ask.task,
               'situation': task.situation, 'hands': task.hands, 'origin': ask.origin,
               'parents': parents_to_list(ask.parents),
               'genome': [float(g) for g in ask.genome], 'command': list(self.command_of(ask)),
               'fitness': float(result['fitness']), 'status': result['status'],
               'cells': None if result.get('cells') is None else [int(c) for c in result['cells']],
               'reached': {h: [float(v) for v in p] for h, p in (result.get('reached') or {}).items()},
               'events': list(result.get('events') or ())[:8], 'worker': worker,
               'episode': int(result.get('episode', 0)), 'wall_time': float(result.get('wall_time', 0.0)),
               'time': self.clock()}
        row['insert'] = self._tell(ask, row)
        self.log.append(row)
        self.since_checkpoint += 1
        # Snapshots every checkpoint_every evaluations, at most once a second (the log is always current).
        if self.since_checkpoint >= self.spec.checkpoint_every and self.clock() - self.last_checkpoint >= 1.0:
            self.checkpoint(STATE_RUNNING)
        return row

    def _tell(self, ask: Ask, row: Mapping[str, Any]) -> str:
        cell = None if row['cells'] is None else tuple(row['cells'])
        outcome = Outcome(row['fitness'], cell, {h: tuple(p) for h, p in row['reached'].items()}, row['status'])
        self.evaluations += 1
        self.statuses[row['status']] += 1
        self.wall_time_sum += row.get('wall_time', 0.0)
        self.reused += row.get('worker') == REUSED
        status = self.alg.tell(ask, outcome, row['command'], row['n'])
        if self.evaluations % self.curve_every == 0 or self.done:
            self.curve.append(progress_row(self.alg.archive, self.evaluations))
        return status

    # -- reporting --------------------------------------------------------------------------------------
    def progress(self) -> Dict[str, Any]:
        """Return evaluations, budget, tasks solved, solutions per solved task, evaluations/s (this run)."""
        m = progress_row(self.alg.archive, self.evaluations)
        sols = self.alg.archive.solutions_per_task()
        dt = self.clock() - self.t_start
        m.update(budget=self.alg.budget, tasks=len(self.tasks), tasks_solved=int((sols > 0).sum()),
                 evaluations_per_second=(self.evaluations - self.n_start) / dt if dt > 0 else 0.0,
                 running=self.running)
        return m

    def summary(self, state: str) -> Dict[str, Any]:
        e = self.spec
        m = summarize(self.alg.archive, self.tasks, self.n_cells)
        prog = self.progress()
        return {
            'algorithm': e.algorithm, 'seed': e.seed, 'situation_seed': e.situation_seed, 'family': e.family,
            'budget': e.budget, 'planned_evaluations': self.alg.budget, 'evaluations': self.evaluations,
            'state': state,
            **{k: m[k] for k in ('tasks', 'tasks_solved', 'tasks_solved_pct', 'solutions',
                                 'solutions_per_solved_task', 'elites', 'qd_score')},
            'statuses': dict(sorted(self.statuses.items())),
            # Over the episodes run here (a reused one cost nothing).
            'mean_episode_wall_time': (self.wall_time_sum / (self.evaluations - self.reused)
                                       if self.evaluations > self.reused else 0.0),
            'reused_episodes': self.reused,
            'evaluations_per_second': prog['evaluations_per_second'],
            'resumed_from': self.resumed, 'curve': list(self.curve), 'per_task': m['per_task'],
        }

    def archives(self) -> List[Dict[str, Any]]:
        return [{'task': t.index, 'situation': t.situation, 'hands': t.hands, 'elites': a.to_list()}
                for t, a in zip(self.tasks, self.alg.archive.archives)]

    def checkpoint(self, state: str) -> Dict[str, Any]:
        """Rewrite archives.json and summary.json."""
        self.since_checkpoint, self.last_checkpoint = 0, self.clock()
        res.write_json(os.path.join(self.folder, 'archives.json'), self.archives())
        summary = self.summary(state)
        res.write_json(os.path.join(self.folder, 'summary.json'), summary, indent=1)
        return summary

    def finish(self, state: Optional[str] = None, plots: bool = True) -> Dict[str, Any]:
        """Write the final archives, summary and plots; close the log. Return the summary."""
        state = state or (STATE_DONE if self.done else STATE_STOPPED)
        kept = self._finished_summary() if self.evaluations == self.n_start and state == STATE_DONE else None
        if kept is not None:        # done when opened: its summary keeps the rates and timings of the run that ran
            self.log.close()
            summary = kept
        else:
            summary = self._final_summary(state)
        if plots:
            from . import plots as pl
            pl.write_experiment_plots(self.folder, summary, self.archives(), self.space,
                                      self.cfg.scenario.cell_size, self.f_max)
        return summary

    def _finished_summary(self) -> Optional[Dict[str, Any]]:
        """Return the summary.json of a finished run of this experiment, or None."""
        path = os.path.join(self.folder, 'summary.json')
        try:
            old = res.read_json(path)
        except (OSError, ValueError):
            return None
        ok = isinstance(old, dict) and old.get('state') == STATE_DONE and old.get('evaluations') == self.evaluations
        return old if ok else None

    def _final_summary(self, state: str) -> Dict[str, Any]:
        if self.curve and self.curve[-1]['evaluations'] != self.evaluations:
            self.curve.append(progress_row(self.alg.archive, self.evaluations))
        try:
            return self.checkpoint(state)
        finally:
            self.log.close()                  # even if the summary fails: the folder's lock goes with it


def _episode_key(task: Task, command: Sequence[float]) -> EpisodeKey:
    return task.situation, task.hands, tuple(float(c) for c in command)


def sibling_episodes(folder: str) -> Dict[EpisodeKey, Dict[str, Any]]:
    """Episodes already run by the experiments beside ``folder`` on the same config and situations.

    Returns ``{(situation, hands, command): result}`` from their logs; an episode is a deterministic function
    of these and the config (its result does not depend on the worker or the order: tested bit for bit), so
    such a result is what running it again would give. Lost-worker rows are left out.
    """
    import yaml

    def sections(path: str) -> Dict[str, Any]:
        with open(path) as f:
            raw = yaml.safe_load(f) or {}
        for key in NOT_EPISODE:         # what is run and how may differ; the physics, controller and task may not
            raw.pop(key, None)
        return raw
    mine = sections(os.path.join(folder, 'config.yaml'))
    situations = res.read_json(os.path.join(folder, 'situations.json'))
    parent, name = os.path.split(os.path.abspath(folder))
    known: Dict[EpisodeKey, Dict[str, Any]] = {}
    for other in sorted(os.listdir(parent)):
        path = os.path.join(parent, other)
        if other == name or not os.path.exists(os.path.join(path, res.LOG)):
            continue
        try:
            same = (sections(os.path.join(path, 'config.yaml')) == mine
                    and res.read_json(os.path.join(path, 'situations.json')) == situations)
        except (OSError, ValueError, yaml.YAMLError):
            continue
        if not same:
            continue
        for row in res.read_log(os.path.join(path, res.LOG)):
            if row.get('status') != WORKER_TIMEOUT:
                key = (row['situation'], row['hands'], tuple(float(c) for c in row['command']))
                result = {k: row.get(k) for k in ('fitness', 'status', 'cells', 'reached', 'events', 'episode')}
                known.setdefault(key, dict(result, wall_time=0.0))
    return known


def run_serial(exp: 'Experiment', evaluate: Evaluate, on_result: Optional[Callable[[Dict[str, Any]], Any]] = None,
               should_stop: Optional[Callable[[], bool]] = None) -> 'Experiment':
    """Run ``exp`` to the end with one in-process evaluator ``evaluate(task, command, genome) -> result dict``."""
    while not exp.done:
        if should_stop and should_stop():
            break
        a = exp.next_ask()
        if a is None:
            break
        t = exp.task_of(a)
        row = exp.record(a, evaluate(t, exp.command_of(a), a.genome), 'in-process')
        if on_result and row is not None:
            on_result(row)
    return exp


def analytic_evaluator(family: 'AnalyticFamily') -> Evaluate:
    """Return an ``evaluate`` for :func:`run_serial` over an :class:`~mtmb_ros.qd.analytic.AnalyticFamily`."""
    def evaluate(task: Task, command: Sequence[float], genome: np.ndarray) -> Dict[str, Any]:
        t0 = time.perf_counter()
        f, cell, reached, status = family.evaluate(task.situation, task.hands, genome)
        return {'fitness': f, 'cells': cell, 'reached': reached, 'status': status,
                'wall_time': time.perf_counter() - t0}
    return evaluate


def new_folder(root: str, algorithm: str, seed: int, clock: Callable[[], float] = time.time) -> str:
    """Return a new experiment folder name under ``root``: ``<algorithm>-s<seed>-<UTC time>``."""
    stamp = time.strftime('%Y%m%d-%H%M%S', time.gmtime(clock()))
    base = os.path.join(root, f'{algorithm}-s{seed}-{stamp}')
    path, k = base, 1
    while os.path.exists(path):
        k += 1
        path = f'{base}-{k}'
    return path


def analytic_family(cfg: 'Config') -> 'AnalyticFamily':
    """Return the analytic family of a configuration (its situations, the scenario's command space, cells)."""
    from mtmb_ros.qd.analytic import AnalyticFamily
    e, sc = cfg.experiment, cfg.scenario
    return AnalyticFamily(e.situations, e.situation_seed, cfg.analytic, CommandSpace(sc.command_x, sc.command_z),
                          sc.cell_size)
