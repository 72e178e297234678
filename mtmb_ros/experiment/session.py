"""The optimizer's phase machine without ROS: start, preparation, dispatch, stop, worker loss, the end.

A :class:`Session` holds one :class:`~mtmb_ros.experiment.lifecycle.Phase` and the experiment of that phase.
It is driven by plain calls: :meth:`Session.start` and :meth:`Session.stop` (the services),
:meth:`Session.accepted` and :meth:`Session.result` (a worker's answer and its result), and :meth:`Session.tick`
(the periodic step: the preparation or the final write ended, evaluations to take back, the end). What it needs
of the outside is a :class:`Shell` (send an evaluation to a worker, say that the status changed, log), a clock,
a ``spawn`` that runs slow work (sampling situations, writing plots) off the caller's thread; the node
(:mod:`mtmb_ros.nodes.optimizer_node`) gives threads and ``time.monotonic``, the tests a fake clock and a
``spawn`` that runs the work when they say so, and ``plots=False`` (the final plots take seconds).

The slow work never touches the phase: it leaves its outcome in :attr:`Session.prepared` or
:attr:`Session.final`, and the next :meth:`Session.tick`, on the caller's thread, acts on it.
"""

from dataclasses import dataclass
import threading
import time
from typing import Any, Callable, Dict, List, Mapping, Optional, Protocol, Sequence, Tuple, TYPE_CHECKING, Union

from mtmb_ros.experiment import request as start_request
from mtmb_ros.experiment import runner
from mtmb_ros.experiment.lifecycle import ActiveMarker, Cancelled, finished_text, Phase, prepare_situations, \
    running_text
from mtmb_ros.experiment.pool import Action, WorkerPool
from mtmb_ros.experiment.summary import Progress
from mtmb_ros.qd.base import Ask
from mtmb_ros.scenario.result import EpisodeResult

if TYPE_CHECKING:
    from mtmb_ros.config import Config
    from mtmb_ros.scenario.situation import Situation


class Shell(Protocol):
    """What a :class:`Session` asks of its host (the node, or a test's fake)."""

    def encode_situations(self, core: Optional[List['Situation']], cfg: 'Config') -> List[Any]:
        """Return what :meth:`send` gets per situation (the node: Situation messages); runs in ``spawn``."""

    def send(self, name: str, ask: Ask, situation: Any, hands: str, command: List[float]) -> None:
        """Send an evaluation to worker ``name``; its answer comes back through :meth:`Session.accepted`."""

    def status_changed(self) -> None:
        """Say that the phase or the message changed (the node publishes its status)."""

    def final_progress(self) -> None:
        """Say that the results are written: the experiment's last progress (the node publishes it)."""

    def log(self, level: str, text: str) -> None:
        """Log ``text`` at ``level`` (info, warn, error)."""


def start_thread(work: Callable[[], None]) -> None:
    """Run ``work`` in a daemon thread (the default ``spawn`` of a :class:`Session`)."""
    threading.Thread(target=work, daemon=True).start()


@dataclass
class Answer:
    """The answer to a start or a stop."""

    success: bool
    message: str
    experiment_id: str = ''
    results_dir: str = ''


Prepared = Union[None, Tuple[runner.Experiment, List[Any]], Exception]


class Session:
    """The experiment an optimizer holds, from its start to its end; one at a time."""

    def __init__(self, shell: Shell, node_raw: Dict[str, Any], root: str, marker: ActiveMarker, pool: WorkerPool,
                 allow_outside: bool = False, clock: Callable[[], float] = time.monotonic,
                 spawn: Callable[[Callable[[], None]], None] = start_thread, plots: bool = True) -> None:
        self.shell, self.node_raw, self.root, self.marker, self.pool = shell, node_raw, root, marker, pool
        self.allow_outside, self.clock, self.spawn, self.plots = allow_outside, clock, spawn, plots
        self.exp: Optional[runner.Experiment] = None
        self.phase, self.message, self.results_dir, self.exp_id = Phase.IDLE, '', '', ''
        self.prepared: Prepared = None
        self.final: Optional[Tuple[Phase, str]] = None
        self.cancel = threading.Event()
        self.situations: List[Any] = []
        self.using: Optional[int] = None    # workers counted in the status message

    # -- the services ---------------------------------------------------------------------------------------
    def start(self, fields: Mapping[str, Any]) -> Answer:
        """Start (or resume) the experiment of a StartExperiment request's ``fields``; its preparation is spawned."""
        if self.phase.busy:
            return Answer(False, f'an experiment is {self.phase.value}: {self.exp_id}')
        try:
            plan = start_request.plan_start(fields, self.node_raw, self.root, self.allow_outside)
            # The folder (identity, config) exists before any work: a kill from now on leaves it resumable.
            start_request.create(plan)
        except ValueError as e:
            return Answer(False, f'bad request: {e}')
        self.exp, self.results_dir, self.exp_id = None, plan.folder, plan.experiment_id
        self.pool.episode_timeout = plan.cfg.experiment.episode_timeout
        self.prepared, self.cancel = None, threading.Event()
        self.set_phase(Phase.PREPARING, 'preparing the situations')
        try:
            self.marker.mark(plan.folder, self.exp_id)
        except OSError as e:     # only the automatic resume after a crash is lost
            self.shell.log('warn', f'cannot write {self.marker.path}: {e}')
        # Sampling Talos situations runs physics (seconds each): off the caller's thread.
        cancel = self.cancel
        self.spawn(lambda: self._prepare(plan, cancel))
        verb = 'resuming' if plan.resume else 'starting'
        return Answer(True, f'experiment {self.exp_id} {verb}', self.exp_id, plan.folder)

    def stop(self) -> Answer:
        """Stop the experiment: its results are written (it resumes later); during the preparation, after it."""
        if self.phase is Phase.RUNNING:
            for name, ask in self.pool.release_all():
                self._release(name, ask, 'experiment stopped')
            self.finish(runner.STATE_STOPPED)
            return Answer(True, f'stopping {self.exp_id}; results in {self.results_dir}')
        if self.phase is Phase.PREPARING:
            self.cancel.set()
            self.set_phase(Phase.STOPPING, 'stopping: the preparation ends after the current situation')
            return Answer(True, f'stopping {self.exp_id} during its preparation; results_dir {self.results_dir} '
                                f'resumes it')
        if self.phase is Phase.STOPPING:
            return Answer(True, f'{self.exp_id} is already stopping')
        return Answer(False, f'no experiment is running ({self.phase.value})')

    def resume_interrupted(self) -> None:
        """Resume the experiment this optimizer held when it was killed (its marker is still there)."""
        try:
            folder = self.marker.read()
        except ValueError as e:
            self.shell.log('warn', f'{e}; removed, nothing resumed')
            self.marker.clear(force=True)
            return
        if folder is None:
            return
        r = self.start({'results_dir': folder})
        if r.success:
            self.shell.log('info', f'resuming the interrupted experiment in {folder}: {r.message}')
        else:
            self.shell.log('warn', f'could not resume the interrupted experiment in {folder}: {r.message}')
            self.marker.clear(force=True)

    def shutdown(self) -> None:
        """Leave a running experiment's folder complete and resumable (a clean shutdown is a stop)."""
        self.cancel.set()
        if self.phase is Phase.RUNNING and self.exp is not None:
            try:
                self.exp.finish(runner.STATE_STOPPED, plots=False)
            except Exception as e:     # the log itself is already complete
                self.shell.log('error', f'could not write the final summary: {e}')
        self.marker.clear()         # resumed by hand only

    # -- the workers' answers -------------------------------------------------------------------------------
    def accepted(self, name: str, ask: Ask, ok: bool, episode: int, message: str) -> None:
        """Take worker ``name``'s answer to the evaluation :meth:`Shell.send` gave it."""
        self._apply(name, self.pool.accepted(name, ask, ok, episode, message, self.clock()))

    def result(self, name: str, episode: int, result: EpisodeResult) -> None:
        """Take a result of worker ``name`` (recorded if it is the one awaited)."""
        self._apply(name, self.pool.result(name, episode, result, self.clock()))

    def _apply(self, name: str, outcome: Optional[Action]) -> None:
        if outcome is None:
            return
        _, ask, what = outcome
        if isinstance(what, EpisodeResult):
            self._record(name, ask, what)
        else:
            self._release(name, ask, what)
            self.dispatch()

    def _release(self, name: str, ask: Ask, why: str) -> None:
        """Return an evaluation to the experiment: it is the next to run, on another worker."""
        if self.exp is not None and ask.id in self.exp.pending:
            self.exp.release(ask)
            self.shell.log('warn', f'{name}: {why}; its evaluation runs again elsewhere')

    def _record(self, name: str, ask: Ask, result: EpisodeResult) -> None:
        if self.exp is None or self.phase is not Phase.RUNNING or ask.id not in self.exp.pending:
            return
        try:
            self.exp.record(ask, result, name)
        except Exception as e:     # e.g. a full disk: the experiment fails, the optimizer stays
            self.fail(f'recording a result failed: {type(e).__name__}: {e}')
            return
        self.dispatch()

    def dispatch(self) -> None:
        """Give one evaluation to every idle, usable worker."""
        if self.phase is not Phase.RUNNING or self.exp is None:
            return
        now = self.clock()
        for name in self.pool.idle(now):
            if self.exp.done:
                return
            ask = self.exp.next_ask()
            if ask is None:
                return
            task = self.exp.task_of(ask)
            self.pool.assign(name, ask, now)
            self.shell.send(name, ask, self.situations[task.situation], task.hands,
                            [float(c) for c in self.exp.command_of(ask)])

    # -- the loop -------------------------------------------------------------------------------------------
    def tick(self) -> None:
        """Start dispatching once prepared; take back lost evaluations; finish when done."""
        if self.prepared is not None:
            self._prepared()
        if self.phase is Phase.STOPPING and self.final is not None:
            self._finished()
        if self.phase is not Phase.RUNNING or self.exp is None:
            return
        for name, ask, why in self.pool.tick(self.clock()):
            self._release(name, ask, why)
        if self.exp.done:
            self.finish()
            return
        self.dispatch()
        self._say_workers()

    def _say_workers(self, force: bool = False) -> None:
        """Keep the status message's worker count current (workers come and go)."""
        using = len(self.pool.usable(self.clock()))
        if using == self.using and not force:
            return
        self.using = using
        assert self.exp is not None, 'workers are counted while an experiment runs'
        self.set_phase(Phase.RUNNING, running_text(using, self.exp.resumed))

    def _prepare(self, plan: start_request.StartPlan, cancel: threading.Event) -> None:
        """Sample (or read back) the situations, then open the experiment (in ``spawn``)."""
        cfg = plan.cfg

        def progress(i: int, n: int) -> None:
            if cancel.is_set():
                raise Cancelled()
            self.message = f'situation {i}/{n} prepared'
        try:
            core, meta = prepare_situations(plan, progress)
            encoded = self.shell.encode_situations(core, cfg)
            progress(cfg.experiment.situations, cfg.experiment.situations)
            self.prepared = (runner.Experiment(plan.folder, cfg, meta), encoded)
        except Exception as e:     # any failure becomes the experiment's status
            self.prepared = e

    def _prepared(self) -> None:
        """Start running once the preparation ended, or report why not."""
        p, self.prepared = self.prepared, None
        if self.phase is Phase.STOPPING or isinstance(p, Cancelled):
            if isinstance(p, tuple):
                p[0].log.close()
            self.set_phase(Phase.IDLE, f'stopped while preparing; results_dir {self.results_dir} resumes it')
            self.shell.log('info', f'experiment {self.exp_id}: {self.message}')
            return
        if isinstance(p, Exception):
            self.set_phase(Phase.FAILED, f'could not start: {p}')
            self.shell.log('error', f'experiment {self.exp_id}: {self.message}')
            return
        assert p is not None, 'called once the preparation ended'
        self.exp, self.situations = p
        self.phase, self.using = Phase.RUNNING, None
        self._say_workers(force=True)
        resumed = f' (resumed after {self.exp.resumed} evaluations)' if self.exp.resumed else ''
        self.shell.log('info', f'experiment {self.exp_id}: {self.exp.spec.algorithm}, budget '
                               f'{self.exp.alg.budget}, {len(self.exp.tasks)} tasks{resumed}')
        self.dispatch()

    def finish(self, state: Optional[str] = None) -> None:
        """Write the final results (in ``spawn``: plots take seconds); then DONE, or IDLE if stopped."""
        exp = self.exp
        self.pool.release_all()
        self.set_phase(Phase.STOPPING, 'writing results')

        def write() -> None:
            try:
                assert exp is not None, 'finish() ends a running experiment'
                # Nothing to plot yet: no empty plots.
                summary = exp.finish(state, plots=self.plots and exp.evaluations > 0)
                phase = Phase.DONE if summary['state'] == runner.STATE_DONE else Phase.IDLE
                msg = finished_text(summary)
            except Exception as e:     # the failure is the experiment's status
                phase, msg = Phase.FAILED, f'writing results failed: {e}'
            self.final = (phase, msg)
        self.final = None
        self.spawn(write)

    def _finished(self) -> None:
        """Go to the final phase once the results are written."""
        assert self.final is not None, 'called once the results are written'
        phase, msg = self.final
        self.final = None
        self.shell.final_progress()
        self.set_phase(phase, msg)
        self.shell.log('info', f'experiment {self.exp_id}: {msg}')

    def fail(self, why: str) -> None:
        """End the experiment as FAILED (its log and a final summary are kept)."""
        self.shell.log('error', why)
        if self.exp is not None:
            for name, ask in self.pool.release_all():
                self._release(name, ask, 'experiment failed')
            try:
                self.exp.finish(runner.STATE_STOPPED, plots=False)
            except Exception as e:     # the log is what counts; it is flushed line by line
                self.shell.log('error', f'could not write the final summary: {e}')
        self.set_phase(Phase.FAILED, why)

    def set_phase(self, phase: Phase, message: str) -> None:
        """Enter ``phase`` with ``message``; an experiment that no longer holds the optimizer leaves no marker."""
        self.phase, self.message = phase, message
        if not phase.busy:
            self.marker.clear()     # ended, stopped or failed: nothing to resume after a restart
        self.shell.status_changed()

    # -- status ---------------------------------------------------------------------------------------------
    def progress(self) -> Optional[Progress]:
        """Return the counts of the experiment (evaluations, budget, tasks solved ...), or None before it opened."""
        return None if self.exp is None else self.exp.progress()

    def workers_usable(self) -> int:
        """Return how many workers can take or are running an evaluation."""
        return len(self.pool.usable(self.clock()))


def fields_of(request: Any, names: Sequence[str] = ('algorithm', 'budget', 'situations', 'seed', 'config_yaml',
                                                    'results_dir')) -> Dict[str, Any]:
    """Return the StartExperiment fields of ``request`` as a mapping (what :meth:`Session.start` takes)."""
    return {k: getattr(request, k) for k in names}
