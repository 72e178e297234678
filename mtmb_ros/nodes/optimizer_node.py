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

This node only turns messages into calls of :class:`mtmb_ros.experiment.session.Session` (the phase machine, over
the request boundary, the worker pool and the experiment), and back; every callback is wrapped by
:mod:`mtmb_ros.nodes.guard`. Parameters: ``config`` (YAML, empty: defaults), ``workers``, ``progress_period``,
``results_root`` (empty: the config's ``experiment.results_root``, from the working directory),
``allow_results_outside_root`` (false: every results folder must resolve inside the results root) and
``resume_interrupted`` (true: a node that was killed or crashed during an experiment resumes it when it starts
again, as under ``mtmb up``'s restarts; a stop, an end or a clean shutdown leaves nothing to resume).
"""

import os
from typing import Any, Dict, List, Optional, TYPE_CHECKING

from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rclpy.task import Future

from mtmb_interfaces.msg import EpisodeResult, ExperimentProgress, ExperimentStatus, Situation
from mtmb_interfaces.srv import GetStatus, RunEpisode, StartExperiment, StopExperiment

from mtmb_ros.config import Config, config_from_dict, raw_config
from mtmb_ros.experiment.lifecycle import ActiveMarker, Phase
from mtmb_ros.experiment.pool import WorkerPool
from mtmb_ros.experiment.session import fields_of, Session
from mtmb_ros.nodes import convert, guard, spinning
from mtmb_ros.nodes.worker_link import RosWorker, RUN_EPISODE_TYPE
from mtmb_ros.qd.base import Ask

if TYPE_CHECKING:
    from mtmb_ros.scenario import situation as core_situation

STATUS_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
STATUS_OF = {Phase.IDLE: ExperimentStatus.STATE_IDLE, Phase.PREPARING: ExperimentStatus.STATE_RUNNING,
             Phase.RUNNING: ExperimentStatus.STATE_RUNNING, Phase.STOPPING: ExperimentStatus.STATE_STOPPING,
             Phase.DONE: ExperimentStatus.STATE_DONE, Phase.FAILED: ExperimentStatus.STATE_FAILED}


class OptimizerNode(Node):
    """ROS shell over a :class:`~mtmb_ros.experiment.session.Session`: messages in, calls out, and back."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__('optimizer_node', **kwargs)
        for name, default in (('config', ''), ('workers', ['']), ('progress_period', 1.0), ('results_root', ''),
                              ('allow_results_outside_root', False), ('resume_interrupted', True)):
            self.declare_parameter(name, default)
        # A bad file fails here, at start-up, not at the first experiment.
        node_raw = raw_config(self.get_parameter('config').value or None)
        node_cfg = config_from_dict(node_raw)
        root = os.path.abspath(self.get_parameter('results_root').value or node_cfg.experiment.results_root)
        allow_outside = bool(self.get_parameter('allow_results_outside_root').value)
        self.workers: Dict[str, RosWorker] = {}
        self.session = Session(self, node_raw, root,
                               ActiveMarker(root, self.get_fully_qualified_name(), self.context.get_domain_id()),
                               WorkerPool(node_cfg.experiment.episode_timeout), allow_outside)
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
        self.status_changed()
        outside = ' (folders outside it allowed)' if allow_outside else ''
        self.get_logger().info(f'ready; results root {root}{outside}')
        if self.get_parameter('resume_interrupted').value:
            self.session.resume_interrupted()

    # -- the Shell of the session ---------------------------------------------------------------------------
    def encode_situations(self, core: Optional[List['core_situation.Situation']], cfg: Config) -> List[Situation]:
        """Return the Situation messages of the prepared situations (analytic ones when ``core`` is None)."""
        if core is not None:
            return [convert.situation_to_msg(s) for s in core]
        return [convert.analytic_situation_msg(i, cfg.experiment.situation_seed)
                for i in range(cfg.experiment.situations)]

    def send(self, name: str, ask: Ask, situation: Situation, hands: str, command: List[float]) -> None:
        """Call worker ``name``'s run_episode; its answer goes to the session."""
        req = RunEpisode.Request(situation=situation, hands=convert.HANDS_TO_MSG[hands], command=command)
        fut = self.workers[name].cli.call_async(req)
        fut.add_done_callback(guard.callback(
            self, lambda f, name=name, ask=ask: self.on_accepted(name, ask, f), 'on_accepted'))

    def status_changed(self) -> None:
        self.pub_status.publish(self.status_msg())

    def final_progress(self) -> None:
        self.publish_progress(force=True)

    def log(self, level: str, text: str) -> None:
        # One call site per severity: rclpy refuses two severities from one line.
        if level == 'info':
            self.get_logger().info(text)
        elif level == 'warn':
            self.get_logger().warn(text)
        else:
            self.get_logger().error(text)

    # -- workers --------------------------------------------------------------------------------------------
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
                self.session.pool.seen(name, False)       # present once its client and subscription are matched
                self.get_logger().info(f'worker {name} found')

    def on_accepted(self, name: str, ask: Ask, fut: Future) -> None:
        try:
            resp = fut.result()
        except Exception as e:     # a failed call is a refusal, not a dead node
            resp = RunEpisode.Response(success=False, message=f'call failed: {e}')
        self.session.accepted(name, ask, resp.success, resp.episode, resp.message)

    def on_result(self, name: str, msg: EpisodeResult) -> None:
        """Give an EpisodeResult of a worker to the session (recorded if it is the one awaited)."""
        self.session.result(name, msg.episode, convert.result_from_msg(msg))

    def tick(self) -> None:
        """Refresh which workers are usable, then step the session."""
        for name, w in self.workers.items():
            self.session.pool.seen(name, w.ready())
        self.session.tick()

    # -- services -------------------------------------------------------------------------------------------
    def on_start(self, request: StartExperiment.Request,
                 response: StartExperiment.Response) -> StartExperiment.Response:
        a = self.session.start(fields_of(request))
        if a.success:
            self.discover()
        response.success, response.message = a.success, a.message
        response.experiment_id, response.results_dir = a.experiment_id, a.results_dir
        return response

    def on_stop(self, request: StopExperiment.Request, response: StopExperiment.Response) -> StopExperiment.Response:
        a = self.session.stop()
        response.success, response.message = a.success, a.message
        return response

    def on_status(self, request: GetStatus.Request, response: GetStatus.Response) -> GetStatus.Response:
        response.status = self.status_msg()
        return response

    def destroy_node(self) -> None:
        """On shutdown (Ctrl-C, SIGTERM), leave a running experiment's folder complete and resumable."""
        self.session.shutdown()
        super().destroy_node()

    # -- status ---------------------------------------------------------------------------------------------
    def progress_msg(self) -> ExperimentProgress:
        s = self.session
        m = ExperimentProgress(experiment_id=s.exp_id, workers=s.workers_usable())
        p = s.progress()
        if p is not None and s.exp is not None:
            m.algorithm = s.exp.spec.algorithm
            m.evaluations, m.budget = p['evaluations'], p['budget']
            m.tasks, m.tasks_solved = p['tasks'], p['tasks_solved']
            m.tasks_solved_pct, m.solutions_per_solved_task = p['tasks_solved_pct'], p['solutions_per_solved_task']
            m.evaluations_per_second = p['evaluations_per_second']
        return m

    def publish_progress(self, force: bool = False) -> None:
        if self.session.phase is Phase.RUNNING or force:
            self.pub_progress.publish(self.progress_msg())

    def status_msg(self) -> ExperimentStatus:
        s = self.session
        return ExperimentStatus(state=STATUS_OF[s.phase], message=s.message, results_dir=s.results_dir,
                                progress=self.progress_msg())


def main(args: Optional[List[str]] = None) -> None:
    """Run the optimizer node."""
    spinning.run([OptimizerNode], args)


if __name__ == '__main__':
    main()
