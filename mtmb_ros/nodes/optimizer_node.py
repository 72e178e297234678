"""Optimizer node: runs MTMB-MAP-Elites and the baselines over every worker it finds, started by service.

Services: ``start_experiment`` (mtmb_interfaces/StartExperiment), ``stop_experiment``, ``get_status``.
Topics: ``experiment_progress`` (ExperimentProgress, once a second while running) and ``experiment_status``
(ExperimentStatus, on every change; transient local, so a late subscriber gets the last one).

Workers are found by name: every ``<namespace>/run_episode`` service of type mtmb_interfaces/RunEpisode on the
graph (the ``workers`` parameter restricts them to a list of namespaces). Evaluations go to every idle worker
(one ask each, asked ahead: with several workers an asynchronous steady state; with one, the paper's
sequential loop), results come back on ``<namespace>/episode_result``. A worker that disappears, refuses,
stays silent for ``episode_timeout`` s or loses its controller gets its evaluation taken back and run
elsewhere (not counted twice), and is benched for a while (:mod:`mtmb_ros.experiment.pool`).

This node only turns messages into calls of plain modules: :mod:`mtmb_ros.experiment.request` (the validation
boundary and the results confinement), :mod:`mtmb_ros.experiment.pool` (the workers),
:mod:`mtmb_ros.experiment.lifecycle` (its phases, the preparation) and
:class:`mtmb_ros.experiment.runner.Experiment` (the experiment). Every callback is wrapped by
:mod:`mtmb_ros.nodes.guard`. Parameters: ``config`` (YAML, empty: defaults), ``workers``, ``progress_period``,
``results_root`` (empty: the config's ``experiment.results_root``, from the working directory),
``allow_results_outside_root`` (false: every results folder must resolve inside the results root) and
``resume_interrupted`` (true: a node that was killed or crashed during an experiment resumes it when it starts
again, as under ``mtmb up``'s restarts; a stop, an end or a clean shutdown leaves nothing to resume).
"""

import os
import threading
import time
from typing import Any, Dict, List, Optional, Tuple, Union

from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rclpy.task import Future

from mtmb_interfaces.msg import EpisodeResult, ExperimentProgress, ExperimentStatus, Situation
from mtmb_interfaces.srv import GetStatus, RunEpisode, StartExperiment, StopExperiment

from mtmb_ros.config import config_from_dict, raw_config
from mtmb_ros.experiment import request as start_request
from mtmb_ros.experiment import runner
from mtmb_ros.experiment.lifecycle import ActiveMarker, Cancelled, finished_text, Phase, prepare_situations, \
    running_text
from mtmb_ros.experiment.pool import Action, WorkerPool
from mtmb_ros.nodes import convert, guard, spinning
from mtmb_ros.nodes.worker_link import RosWorker, RUN_EPISODE_TYPE
from mtmb_ros.qd.base import Ask

STATUS_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                        durability=DurabilityPolicy.TRANSIENT_LOCAL)


STATUS_OF = {Phase.IDLE: ExperimentStatus.STATE_IDLE, Phase.PREPARING: ExperimentStatus.STATE_RUNNING,
             Phase.RUNNING: ExperimentStatus.STATE_RUNNING, Phase.STOPPING: ExperimentStatus.STATE_STOPPING,
             Phase.DONE: ExperimentStatus.STATE_DONE, Phase.FAILED: ExperimentStatus.STATE_FAILED}


class OptimizerNode(Node):
    """ROS shell over the request boundary, the worker pool and :class:`~mtmb_ros.experiment.runner.Experiment`."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__('optimizer_node', **kwargs)
        self.declare_parameter('config', '')
        self.declare_parameter('workers', [''])
        self.declare_parameter('progress_period', 1.0)
        self.declare_parameter('results_root', '')
        self.declare_parameter('allow_results_outside_root', False)
        self.declare_parameter('resume_interrupted', True)
        self.config_path = self.get_parameter('config').value or None
        # A bad file fails here, at start-up, not at the first experiment.
        self.node_raw = raw_config(self.config_path)
        node_cfg = config_from_dict(self.node_raw)
        self.root = os.path.abspath(self.get_parameter('results_root').value or node_cfg.experiment.results_root)
        self.marker = ActiveMarker(self.root, self.get_fully_qualified_name(), self.context.get_domain_id())
        self.allow_outside = bool(self.get_parameter('allow_results_outside_root').value)
        self.workers: Dict[str, RosWorker] = {}
        self.pool = WorkerPool(node_cfg.experiment.episode_timeout)
        self.exp: Optional[runner.Experiment] = None
        self.phase, self.message, self.results_dir, self.exp_id = Phase.IDLE, '', '', ''
        self.prepared: Union[None, Tuple[runner.Experiment, List[Situation]], Exception] = None
        self.final: Optional[Tuple[Phase, str]] = None
        self.cancel = threading.Event()
        self.situation_msgs: List[Situation] = []
        self.using: Optional[int] = None    # workers counted in the status message
        self.pub_progress = self.create_publisher(ExperimentProgress, 'experiment_progress', 10)
        self.pub_status = self.create_publisher(ExperimentStatus, 'experiment_status', STATUS_QOS)
        self.create_service(StartExperiment, 'start_experiment', guard.service(self, self.on_start))
        self.create_service(StopExperiment, 'stop_experiment', guard.service(self, self.on_stop))
        self.create_service(GetStatus, 'get_status', guard.service(self, self.on_status))
        self.create_timer(1.0, guard.callback(self, self.discover))
        self.create_timer(0.1, guard.callback(self, self.tick))
        self.create_timer(float(self.get_parameter('progress_period').value),
                          guard.callback(self, self.publish_progress))
        self.discover()             # workers already on the graph, without waiting for the first timer tick
        self.publish_status()
        self.get_logger().info(f'ready; results root {self.root}'
                               + (' (folders outside it allowed)' if self.allow_outside else ''))
        if self.get_parameter('resume_interrupted').value:
            self._resume_interrupted()

    def _resume_interrupted(self) -> None:
        """Resume the experiment this node held when it was killed (its marker is still there)."""
        try:
            folder = self.marker.read()
        except ValueError as e:
            self.get_logger().warn(f'{e}; removed, nothing resumed')
            self.marker.clear(force=True)
            return
        if folder is None:
            return
        r = self.on_start(StartExperiment.Request(results_dir=folder), StartExperiment.Response())
        if r.success:
            self.get_logger().info(f'resuming the interrupted experiment in {folder}: {r.message}')
        else:
            self.get_logger().warn(f'could not resume the interrupted experiment in {folder}: {r.message}')
            self.marker.clear(force=True)

    # -- workers ------------------------------------------------------------------------------------------
    def discover(self) -> None:
        """Add the worker namespaces that appeared on the graph."""
        only = [w for w in self.get_parameter('workers').value if w]
        for srv, types in self.get_service_names_and_types():
            if not srv.endswith('/run_episode') or RUN_EPISODE_TYPE not in types:
                continue
            ns = srv[:-len('/run_episode')]
            if only and ns not in only and ns.lstrip('/') not in only:
                continue
            name = ns or '/'
            if name not in self.workers:
                self.workers[name] = RosWorker(self, ns, name)
                self.pool.seen(name, False)       # present once its client and subscription are matched
                self.get_logger().info(f'worker {name} found')

    def _refresh_workers(self) -> None:
        for name, w in self.workers.items():
            self.pool.seen(name, w.ready())

    def _release(self, name: str, ask: Ask, why: str) -> None:
        """Return an evaluation to the experiment: it is the next to run, on another worker."""
        if self.exp is not None and ask.id in self.exp.pending:
            self.exp.release(ask)
            self.get_logger().warn(f'{name}: {why}; its evaluation runs again elsewhere')

    def _apply(self, name: str, outcome: Optional[Action]) -> None:
        if outcome is None:
            return
        kind, ask, what = outcome
        if kind == 'take_back':
            self._release(name, ask, what)
            self.dispatch()
        else:
            self._record(name, ask, what)

    def dispatch(self) -> None:
        """Give one evaluation to every idle, usable worker."""
        if self.phase is not Phase.RUNNING or self.exp is None:
            return
        now = time.monotonic()
        for name in self.pool.idle(now):
            if self.exp.done:
                return
            ask = self.exp.next_ask()
            if ask is None:
                return
            task = self.exp.task_of(ask)
            req = RunEpisode.Request(situation=self.situation_msgs[task.situation],
                                     hands=convert.HANDS_TO_MSG[task.hands],
                                     command=[float(c) for c in self.exp.command_of(ask)])
            self.pool.assign(name, ask, now)
            fut = self.workers[name].cli.call_async(req)
            fut.add_done_callback(guard.callback(
                self, lambda f, name=name, ask=ask: self.on_accepted(name, ask, f), 'on_accepted'))

    def on_accepted(self, name: str, ask: Ask, fut: Future) -> None:
        try:
            resp = fut.result()
        except Exception as e:     # a failed call is a refusal, not a dead node
            resp = RunEpisode.Response(success=False, message=f'call failed: {e}')
        self._apply(name, self.pool.accepted(name, ask, resp.success, resp.episode, resp.message,
                                             time.monotonic()))

    def on_result(self, name: str, msg: EpisodeResult) -> None:
        """Record an EpisodeResult of a worker if it is the one we wait for."""
        self._apply(name, self.pool.result(name, msg.episode, convert.result_dict_from_msg(msg), time.monotonic()))

    def _record(self, name: str, ask: Ask, result: Dict[str, Any]) -> None:
        if self.exp is None or self.phase is not Phase.RUNNING or ask.id not in self.exp.pending:
            return
        try:
            self.exp.record(ask, result, name)
        except Exception as e:     # e.g. a full disk: the experiment fails, the node stays
            self.fail(f'recording a result failed: {type(e).__name__}: {e}')
            return
        self.dispatch()

    # -- the experiment loop --------------------------------------------------------------------------------
    def tick(self) -> None:
        """Start dispatching once prepared; watch workers; finish when done."""
        if self.prepared is not None:
            self._prepared()
        if self.phase is Phase.STOPPING and self.final is not None:
            self._finished()
        self._refresh_workers()
        if self.phase is not Phase.RUNNING or self.exp is None:
            return
        for name, ask, why in self.pool.tick(time.monotonic()):
            self._release(name, ask, why)
        if self.exp.done:
            self.finish()
            return
        self.dispatch()
        self._say_workers()

    def _say_workers(self, force: bool = False) -> None:
        """Keep the status message's worker count current (workers come and go)."""
        using = len(self.pool.usable(time.monotonic()))
        if using == self.using and not force:
            return
        self.using = using
        assert self.exp is not None, 'workers are counted while an experiment runs'
        self.set_phase(Phase.RUNNING, running_text(using, self.exp.resumed))

    def on_start(self, request: StartExperiment.Request,
                 response: StartExperiment.Response) -> StartExperiment.Response:
        if self.phase.busy:
            response.success, response.message = False, f'an experiment is {self.phase.value}: {self.exp_id}'
            return response
        fields = {k: getattr(request, k) for k in ('algorithm', 'budget', 'situations', 'seed', 'config_yaml',
                                                   'results_dir')}
        try:
            plan = start_request.plan_start(fields, self.node_raw, self.root, self.allow_outside)
            # The folder (identity, config) exists before any work: a kill from now on leaves it resumable.
            start_request.create(plan)
        except ValueError as e:
            response.success, response.message = False, f'bad request: {e}'
            return response
        self.discover()
        self.exp, self.cfg, self.results_dir, self.exp_id = None, plan.cfg, plan.folder, plan.experiment_id
        self.pool.episode_timeout = plan.cfg.experiment.episode_timeout
        self.prepared, self.cancel = None, threading.Event()
        self.set_phase(Phase.PREPARING, 'preparing the situations')
        try:
            self.marker.mark(plan.folder, self.exp_id)
        except OSError as e:     # only the automatic resume after a crash is lost
            self.get_logger().warn(f'cannot write {self.marker.path}: {e}')
        # Sampling Talos situations runs physics (seconds each): off the executor's thread.
        threading.Thread(target=self._prepare, args=(plan, self.cancel), daemon=True).start()
        verb = 'resuming' if plan.resume else 'starting'
        response.success, response.message = True, f'experiment {self.exp_id} {verb}'
        response.experiment_id, response.results_dir = self.exp_id, plan.folder
        return response

    def _prepare(self, plan: start_request.StartPlan, cancel: threading.Event) -> None:
        """Sample (or read back) the situations, then open the experiment (worker thread)."""
        cfg = plan.cfg

        def progress(i: int, n: int) -> None:
            if cancel.is_set():
                raise Cancelled()
            self.message = f'situation {i}/{n} prepared'
        try:
            core, meta = prepare_situations(plan, progress)
            if core is not None:
                msgs = [convert.situation_to_msg(s) for s in core]
            else:
                msgs = [convert.analytic_situation_msg(i, cfg.experiment.situation_seed)
                        for i in range(cfg.experiment.situations)]
            progress(cfg.experiment.situations, cfg.experiment.situations)
            self.prepared = (runner.Experiment(plan.folder, cfg, meta), msgs)
        except Exception as e:     # any failure becomes the experiment's status, not a dead node
            self.prepared = e

    def _prepared(self) -> None:
        """Start running once the preparation ended, or report why not (from tick, on the executor's thread)."""
        p, self.prepared = self.prepared, None
        if self.phase is Phase.STOPPING or isinstance(p, Cancelled):
            if isinstance(p, tuple):
                p[0].log.close()
            self.set_phase(Phase.IDLE, f'stopped while preparing; results_dir {self.results_dir} resumes it')
            self.get_logger().info(f'experiment {self.exp_id}: {self.message}')
            return
        if isinstance(p, Exception):
            self.set_phase(Phase.FAILED, f'could not start: {p}')
            self.get_logger().error(f'experiment {self.exp_id}: {self.message}')
            return
        assert p is not None, 'called once the preparation ended'
        self.exp, self.situation_msgs = p
        self.phase, self.using = Phase.RUNNING, None
        self._say_workers(force=True)
        resumed = f' (resumed after {self.exp.resumed} evaluations)' if self.exp.resumed else ''
        self.get_logger().info(f'experiment {self.exp_id}: {self.exp.spec.algorithm}, budget '
                               f'{self.exp.alg.budget}, {len(self.exp.tasks)} tasks{resumed}')
        self.dispatch()

    def finish(self, state: Optional[str] = None) -> None:
        """Write the final results (in a thread: plots take seconds); then DONE, or IDLE if stopped."""
        exp = self.exp
        self.pool.release_all()
        self.set_phase(Phase.STOPPING, 'writing results')

        def write() -> None:
            try:
                assert exp is not None, 'finish() ends a running experiment'
                summary = exp.finish(state, plots=exp.evaluations > 0)   # nothing to plot yet: no empty plots
                phase = Phase.DONE if summary['state'] == runner.STATE_DONE else Phase.IDLE
                msg = finished_text(summary)
            except Exception as e:     # the failure is the experiment's status
                phase, msg = Phase.FAILED, f'writing results failed: {e}'
            self.final = (phase, msg)
        self.final = None
        threading.Thread(target=write, daemon=True).start()

    def _finished(self) -> None:
        """Go idle once the results are written (from tick, on the executor's thread)."""
        assert self.final is not None, 'called once the results are written'
        phase, msg = self.final
        self.final = None
        self.publish_progress(force=True)
        self.set_phase(phase, msg)
        self.get_logger().info(f'experiment {self.exp_id}: {msg}')

    def fail(self, why: str) -> None:
        self.get_logger().error(why)
        if self.exp is not None:
            for name, ask in self.pool.release_all():
                self._release(name, ask, 'experiment failed')
            try:
                self.exp.finish(runner.STATE_STOPPED, plots=False)
            except Exception as e:     # the log is what counts; it is flushed line by line
                self.get_logger().error(f'could not write the final summary: {e}')
        self.set_phase(Phase.FAILED, why)

    def on_stop(self, request: StopExperiment.Request, response: StopExperiment.Response) -> StopExperiment.Response:
        if self.phase is Phase.RUNNING:
            for name, ask in self.pool.release_all():
                self._release(name, ask, 'experiment stopped')
            self.finish(runner.STATE_STOPPED)
            response.success, response.message = True, f'stopping {self.exp_id}; results in {self.results_dir}'
        elif self.phase is Phase.PREPARING:
            self.cancel.set()
            self.set_phase(Phase.STOPPING, 'stopping: the preparation ends after the current situation')
            response.success = True
            response.message = (f'stopping {self.exp_id} during its preparation; results_dir {self.results_dir} '
                                f'resumes it')
        elif self.phase is Phase.STOPPING:
            response.success, response.message = True, f'{self.exp_id} is already stopping'
        else:
            response.success, response.message = False, f'no experiment is running ({self.phase.value})'
        return response

    def destroy_node(self) -> None:
        """On shutdown (Ctrl-C, SIGTERM), leave a running experiment's folder complete and resumable."""
        self.cancel.set()
        if self.phase is Phase.RUNNING and self.exp is not None:
            try:
                self.exp.finish(runner.STATE_STOPPED, plots=False)
            except Exception as e:     # the log itself is already complete
                self.get_logger().error(f'could not write the final summary: {e}')
        self.marker.clear()         # a clean shutdown (Ctrl-C, SIGTERM) is a stop: resumed by hand only
        super().destroy_node()

    # -- status -------------------------------------------------------------------------------------------
    def progress_msg(self) -> ExperimentProgress:
        m = ExperimentProgress(experiment_id=self.exp_id, workers=len(self.pool.usable(time.monotonic())))
        if self.exp is not None:
            p = self.exp.progress()
            m.algorithm = self.exp.spec.algorithm
            m.evaluations, m.budget, m.tasks = p['evaluations'], p['budget'], p['tasks']
            m.tasks_solved, m.tasks_solved_pct = p['tasks_solved'], p['tasks_solved_pct']
            m.solutions_per_solved_task = p['solutions_per_solved_task']
            m.evaluations_per_second = p['evaluations_per_second']
        return m

    def publish_progress(self, force: bool = False) -> None:
        if self.phase is Phase.RUNNING or force:
            self.pub_progress.publish(self.progress_msg())

    def status_msg(self) -> ExperimentStatus:
        return ExperimentStatus(state=STATUS_OF[self.phase], message=self.message, results_dir=self.results_dir,
                                progress=self.progress_msg())

    def set_phase(self, phase: Phase, message: str) -> None:
        self.phase, self.message = phase, message
        if not phase.busy:
            self.marker.clear()     # ended, stopped or failed: nothing to resume after a restart
        self.publish_status()

    def publish_status(self) -> None:
        self.pub_status.publish(self.status_msg())

    def on_status(self, request: GetStatus.Request, response: GetStatus.Response) -> GetStatus.Response:
        response.status = self.status_msg()
        return response


def main(args: Optional[List[str]] = None) -> None:
    """Run the optimizer node."""
    spinning.run([OptimizerNode], args)


if __name__ == '__main__':
    main()
