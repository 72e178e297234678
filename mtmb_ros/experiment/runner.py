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
from typing import Any, Callable, cast, Counter, Deque, Dict, List, Optional, Sequence, Tuple, \
    TYPE_CHECKING

import numpy as np

from mtmb_ros.qd import make_algorithm
from mtmb_ros.qd.base import Ask
from mtmb_ros.qd.metrics import CurvePoint, progress_row, summarize
from mtmb_ros.qd.space import make_tasks, Task
from mtmb_ros.scenario.result import EpisodeResult, WORKER_TIMEOUT
from . import results as res
from .evaluators import Evaluate
from .folder import check_identity, episode_key, EpisodeKey, folder_files, sibling_episodes
from .log_row import LogRow
from .situations import FolderSituation
from .summary import Progress, Summary, TaskArchive

if TYPE_CHECKING:
    from mtmb_ros.config import Config

REUSED = 'reused'     # the worker of a log row taken from a sibling experiment's log (reuse_episodes)
STATE_RUNNING, STATE_DONE, STATE_STOPPED = 'running', 'done', 'stopped'


class Experiment:
    """An experiment in ``folder`` (created, or resumed when it already has a log)."""

    def __init__(self, folder: str, cfg: 'Config', situations_meta: Sequence[FolderSituation] = (),
                 clock: Callable[[], float] = time.time) -> None:
        self.folder, self.cfg, self.clock = folder, cfg, clock
        e = self.spec = cfg.experiment
        self.tasks = make_tasks(e.situations, e.hands)
        self.behavior = cfg.behavior
        self.space = self.behavior.commands()
        self.f_max = self.behavior.f_max
        self.n_cells = self.behavior.n_cells()
        self.alg = make_algorithm(e.algorithm, self.tasks, e.budget, e.seed, self.f_max, cfg.algorithm_params(),
                                  cfg.variation)
        self._check_or_write_config(situations_meta)
        self.pending: Dict[int, Ask] = {}     # ask id -> Ask, asked and not yet told
        self.retry: Deque[Ask] = collections.deque()      # asks to run (again) before asking anew
        self.attempts: Counter[int] = collections.Counter()
        self.statuses: Counter[str] = collections.Counter()
        self.curve: List[CurvePoint] = []
        self.curve_every = max(1, self.alg.budget // e.curve_points)
        self.evaluations = 0
        self.wall_time_sum = 0.0
        self.reused = 0
        self.log = res.EvalLog(os.path.join(folder, res.LOG))     # the writer's lock first: then replay
        try:
            self.resumed = self._replay(res.read_rows(os.path.join(folder, res.LOG)))
            self.known: Dict[EpisodeKey, EpisodeResult] = sibling_episodes(folder) if e.reuse_episodes else {}
        except BaseException:
            self.log.close()
            raise
        self.t_start, self.n_start = self.clock(), self.evaluations
        self.since_checkpoint, self.last_checkpoint = 0, 0.0

    # -- folder ------------------------------------------------------------------------------------------
    def _check_or_write_config(self, situations_meta: Sequence[FolderSituation]) -> None:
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

    def _replay(self, rows: Sequence[LogRow]) -> int:
        """Make the asks of the logged rows again and tell them their logged results; return the rows."""
        alg = self.alg
        for row in rows:
            while alg.asked < row.asked:
                a = alg.ask()
                if a is None:
                    raise ValueError(f'{self.folder}: the log asks more than the algorithm proposes')
                self.pending[a.id] = a
            a = self.pending.pop(row.ask, None)
            if (a is None or a.task != row.task or not np.allclose(a.genome, row.genome, atol=1e-12)
                    or (row.parents is not None and row.parents != tuple(a.parents))):
                raise ValueError(f'{self.folder}: evaluation {row.n} does not match the algorithm replayed '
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
            known = self.known.get(episode_key(self.tasks[a.task], self.command_of(a)))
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

    def record(self, ask: Ask, result: EpisodeResult, worker: str = '') -> Optional[LogRow]:
        """Tell the result of ``ask``; return its log row, or None when it is to be run again.

        A ``worker_timeout`` (the worker was lost, not the robot) puts the ask back to be run again, up to
        ``worker_retries`` times; then it is recorded like any other status.
        """
        if ask.id not in self.pending:
            raise ValueError(f'ask {ask.id} is not running')
        if result.status == WORKER_TIMEOUT and self.attempts[ask.id] < self.spec.worker_retries:
            self.attempts[ask.id] += 1
            del self.pending[ask.id]
            self.retry.appendleft(ask)
            return None
        del self.pending[ask.id]
        task = self.tasks[ask.task]
        row = LogRow(self.evaluations + 1, ask.id, self.alg.asked, ask.task, task.situation, task.hands, ask.origin,
                     tuple(ask.parents), tuple(float(g) for g in ask.genome), self.command_of(ask),
                     float(result.fitness), result.status,
                     None if result.cells is None else tuple(int(c) for c in result.cells),
                     {h: tuple(float(v) for v in p) for h, p in result.reached.items()}, tuple(result.events[:8]),
                     worker, int(result.episode), float(result.wall_time), self.clock())
        row.insert = self._tell(ask, row)
        self.log.append(row)
        self.since_checkpoint += 1
        # Snapshots every checkpoint_every evaluations, at most once a second (the log is always current).
        if self.since_checkpoint >= self.spec.checkpoint_every and self.clock() - self.last_checkpoint >= 1.0:
            self.checkpoint(STATE_RUNNING)
        return row

    def _tell(self, ask: Ask, row: LogRow) -> str:
        self.evaluations += 1
        self.statuses[row.status] += 1
        self.wall_time_sum += row.wall_time
        self.reused += row.worker == REUSED
        status = self.alg.tell(ask, row.outcome(), row.command, row.n)
        if self.evaluations % self.curve_every == 0 or self.done:
            self.curve.append(progress_row(self.alg.archive, self.evaluations))
        return status

    # -- reporting --------------------------------------------------------------------------------------
    def progress(self) -> Progress:
        """Return evaluations, budget, tasks solved, solutions per solved task, evaluations/s (this run)."""
        m = progress_row(self.alg.archive, self.evaluations)
        sols = self.alg.archive.solutions_per_task()
        dt = self.clock() - self.t_start
        return {**m, 'budget': self.alg.budget, 'tasks': len(self.tasks), 'tasks_solved': int((sols > 0).sum()),
                'evaluations_per_second': (self.evaluations - self.n_start) / dt if dt > 0 else 0.0,
                'running': self.running}

    def summary(self, state: str) -> Summary:
        """Return the content of ``summary.json`` in ``state``."""
        e = self.spec
        m = summarize(self.alg.archive, self.tasks, self.n_cells)
        prog = self.progress()
        return {
            'algorithm': e.algorithm, 'seed': e.seed, 'situation_seed': e.situation_seed, 'family': e.family,
            'budget': e.budget, 'planned_evaluations': self.alg.budget, 'evaluations': self.evaluations,
            'state': state, 'tasks': m['tasks'], 'tasks_solved': m['tasks_solved'],
            'tasks_solved_pct': m['tasks_solved_pct'], 'solutions': m['solutions'],
            'solutions_per_solved_task': m['solutions_per_solved_task'], 'elites': m['elites'],
            'qd_score': m['qd_score'],
            'statuses': dict(sorted(self.statuses.items())),
            # Over the episodes run here (a reused one cost nothing).
            'mean_episode_wall_time': (self.wall_time_sum / (self.evaluations - self.reused)
                                       if self.evaluations > self.reused else 0.0),
            'reused_episodes': self.reused,
            'evaluations_per_second': prog['evaluations_per_second'],
            'resumed_from': self.resumed, 'curve': list(self.curve), 'per_task': m['per_task'],
        }

    def archives(self) -> List[TaskArchive]:
        return [{'task': t.index, 'situation': t.situation, 'hands': t.hands, 'elites': a.to_list()}
                for t, a in zip(self.tasks, self.alg.archive.archives)]

    def checkpoint(self, state: str) -> Summary:
        """Rewrite archives.json and summary.json."""
        self.since_checkpoint, self.last_checkpoint = 0, self.clock()
        res.write_json(os.path.join(self.folder, 'archives.json'), self.archives())
        summary = self.summary(state)
        res.write_json(os.path.join(self.folder, 'summary.json'), summary, indent=1)
        return summary

    def finish(self, state: Optional[str] = None, plots: bool = True) -> Summary:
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
            pl.write_experiment_plots(self.folder, summary, self.archives(), self.behavior)
        return summary

    def _finished_summary(self) -> Optional[Summary]:
        """Return the summary.json of a finished run of this experiment, or None."""
        path = os.path.join(self.folder, 'summary.json')
        try:
            old = res.read_json(path)
        except (OSError, ValueError):
            return None
        ok = isinstance(old, dict) and old.get('state') == STATE_DONE and old.get('evaluations') == self.evaluations
        return cast(Summary, old) if ok else None

    def _final_summary(self, state: str) -> Summary:
        if self.curve and self.curve[-1]['evaluations'] != self.evaluations:
            self.curve.append(progress_row(self.alg.archive, self.evaluations))
        try:
            return self.checkpoint(state)
        finally:
            self.log.close()                  # even if the summary fails: the folder's lock goes with it


def run_serial(exp: 'Experiment', evaluate: Evaluate, on_result: Optional[Callable[[LogRow], Any]] = None,
               should_stop: Optional[Callable[[], bool]] = None) -> 'Experiment':
    """Run ``exp`` to the end with one in-process evaluator ``evaluate(task, command, genome) -> EpisodeResult``."""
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
