"""Optimizer node: runs MTMB-MAP-Elites and the baselines over every worker it finds, started by service.

Services: ``start_experiment`` (mtmb_interfaces/StartExperiment), ``stop_experiment``, ``get_status``.
Topics: ``experiment_progress`` (ExperimentProgress, once a second while running) and ``experiment_status``
(ExperimentStatus, on every change; transient local, so a late subscriber gets the last one).

Workers are found by name: every ``<namespace>/run_episode`` service of type mtmb_interfaces/RunEpisode on the
graph (the ``workers`` parameter restricts them to a list of namespaces). Evaluations go to every idle worker
(one ask each, asked ahead: with several workers an asynchronous steady state; with one, the paper's
sequential loop), results come back on ``<namespace>/episode_result``. A worker that disappears, refuses, or
stays silent for ``episode_timeout`` s gets its evaluation taken back and run elsewhere (not counted twice).

Everything about the experiment itself is :class:`mtmb_ros.experiment.runner.Experiment`; this node only turns
messages into its calls. Parameters: ``config`` (YAML, empty: defaults), ``workers``, ``progress_period``.
"""

import os
import threading
import time

from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
import yaml

from mtmb_interfaces.msg import EpisodeResult, ExperimentProgress, ExperimentStatus
from mtmb_interfaces.srv import GetStatus, RunEpisode, StartExperiment, StopExperiment

from mtmb_ros.config import config_from_dict, load_config, merge
from mtmb_ros.experiment import runner
from mtmb_ros.nodes import convert, spinning
from mtmb_ros.nodes.sim_node import LOCKSTEP_QOS

IDLE, PREPARING, RUNNING, STOPPING = 'idle', 'preparing', 'running', 'stopping'
STATUS_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                        durability=DurabilityPolicy.TRANSIENT_LOCAL)
RUN_EPISODE_TYPE = 'mtmb_interfaces/srv/RunEpisode'


class Worker:
    """One worker namespace seen from the optimizer: its client, its result subscription, its evaluation."""

    def __init__(self, node, ns):
        self.ns = ns
        self.cli = node.create_client(RunEpisode, f'{ns}/run_episode')
        self.sub = node.create_subscription(EpisodeResult, f'{ns}/episode_result',
                                            lambda m: node.on_result(self, m), LOCKSTEP_QOS)
        self.ask = None           # the evaluation it runs
        self.episode = None       # its episode id, once the worker accepted it
        self.since = 0.0
        self.refusals = 0
        self.benched_until = 0.0  # not used before this time (it refused or timed out)
        self.early = {}           # results that arrived before the service's answer (no order across DDS)

    @property
    def name(self):
        return self.ns or '/'

    def ready(self):
        return self.cli.service_is_ready() and self.sub.get_publisher_count() > 0


class OptimizerNode(Node):
    """ROS shell over :class:`~mtmb_ros.experiment.runner.Experiment`."""

    def __init__(self, **kwargs):
        super().__init__('optimizer_node', **kwargs)
        self.declare_parameter('config', '')
        self.declare_parameter('workers', [''])
        self.declare_parameter('progress_period', 1.0)
        self.config_path = self.get_parameter('config').value or None
        load_config(self.config_path)     # fail at start-up, not at the first experiment, on a bad file
        self.workers = {}
        self.exp = None
        self.state, self.message, self.results_dir, self.exp_id = ExperimentStatus.STATE_IDLE, '', '', ''
        self.phase = IDLE
        self.prepared = self.final = None
        self.situation_msgs = []
        self.pub_progress = self.create_publisher(ExperimentProgress, 'experiment_progress', 10)
        self.pub_status = self.create_publisher(ExperimentStatus, 'experiment_status', STATUS_QOS)
        self.create_service(StartExperiment, 'start_experiment', self.on_start)
        self.create_service(StopExperiment, 'stop_experiment', self.on_stop)
        self.create_service(GetStatus, 'get_status', self.on_status)
        self.create_timer(1.0, self.discover)
        self.create_timer(0.1, self.tick)
        self.create_timer(float(self.get_parameter('progress_period').value), self.publish_progress)
        self.discover()             # workers already on the graph, without waiting for the first timer tick
        self.publish_status()
        self.get_logger().info('ready')

    # -- workers ------------------------------------------------------------------------------------------
    def discover(self):
        """Add the worker namespaces that appeared on the graph."""
        only = [w for w in self.get_parameter('workers').value if w]
        for name, types in self.get_service_names_and_types():
            if not name.endswith('/run_episode') or RUN_EPISODE_TYPE not in types:
                continue
            ns = name[:-len('/run_episode')]
            if only and ns not in only and ns.lstrip('/') not in only:
                continue
            if ns not in self.workers:
                self.workers[ns] = Worker(self, ns)
                self.get_logger().info(f'worker {ns or "/"} found')

    def _take_back(self, w, why):
        """Return the worker's evaluation to the experiment (it runs again elsewhere)."""
        if w.ask is not None and self.exp is not None and w.ask.id in self.exp.pending:
            self.exp.release(w.ask)
            self.get_logger().warn(f'{w.name}: {why}; its evaluation runs again')
        w.ask, w.episode = None, None

    def dispatch(self):
        """Give one evaluation to every idle, ready worker."""
        now = time.monotonic()
        for w in self.workers.values():
            if w.ask is not None or now < w.benched_until or self.exp.done:
                continue
            if not w.ready():
                continue
            ask = self.exp.next_ask()
            if ask is None:
                return
            task = self.exp.task_of(ask)
            req = RunEpisode.Request(situation=self.situation_msgs[task.situation],
                                     hands=convert.HANDS_TO_MSG[task.hands],
                                     command=[float(c) for c in self.exp.command_of(ask)])
            w.ask, w.episode, w.since = ask, None, now
            w.cli.call_async(req).add_done_callback(lambda fut, w=w, ask=ask: self.on_accepted(w, ask, fut))

    def on_accepted(self, w, ask, fut):
        if w.ask is not ask:
            return
        try:
            resp = fut.result()
        except Exception as e:     # noqa: B902 (a failed call must not kill the node)
            resp = RunEpisode.Response(success=False, message=f'call failed: {e}')
        if resp.success:
            w.episode, w.refusals = resp.episode, 0
            early, w.early = w.early.pop(resp.episode, None), {}
            if early is not None:
                self.on_result(w, early)
            return
        w.refusals += 1
        w.benched_until = time.monotonic() + min(30.0, 2.0 ** w.refusals)
        self._take_back(w, f'refused the episode ({resp.message})')
        if w.refusals >= 3 and all(x.refusals >= 3 for x in self.workers.values()):
            self.fail(f'every worker refuses episodes; last answer from {w.name}: {resp.message}')

    def on_result(self, w, msg):
        """Record an EpisodeResult of a worker if it is the one we wait for."""
        if w.ask is not None and w.episode is None:
            w.early[msg.episode] = msg
            return
        if w.ask is None or msg.episode != w.episode or self.exp is None:
            return
        ask, w.ask, w.episode = w.ask, None, None
        if ask.id not in self.exp.pending:
            return
        result = result_from_msg(msg)
        self.exp.record(ask, result, w.name)
        if self.phase == RUNNING:
            self.dispatch()

    # -- the experiment loop --------------------------------------------------------------------------------
    def tick(self):
        """Start dispatching once prepared; watch workers; finish when done."""
        if self.phase == PREPARING and self.prepared is not None:
            self._begin()
        if self.phase == STOPPING and self.final is not None:
            self._finished()
        if self.phase != RUNNING:
            return
        now = time.monotonic()
        limit = self.exp.spec.episode_timeout
        for w in self.workers.values():
            if w.ask is None:
                continue
            if not w.cli.service_is_ready():
                self._take_back(w, 'left the graph')
            elif now - w.since > limit:
                w.benched_until = now + 10.0
                self._take_back(w, f'no result after {limit:g} s')
        if self.exp.done:
            self.finish()
        else:
            self.dispatch()

    def on_start(self, request, response):
        if self.phase != IDLE:
            response.success, response.message = False, f'an experiment is {self.phase}: {self.exp_id}'
            return response
        try:
            cfg, folder = self._experiment_config(request)
        except ValueError as e:
            response.success, response.message = False, f'bad request: {e}'
            return response
        self.discover()
        self.cfg, self.results_dir, self.exp_id = cfg, folder, os.path.basename(folder)
        self.prepared, self.phase = None, PREPARING
        self.set_state(ExperimentStatus.STATE_RUNNING, 'preparing the situations')
        # Sampling Talos situations runs physics (seconds each): off the executor's thread.
        threading.Thread(target=self._prepare, daemon=True).start()
        response.success, response.message = True, f'experiment {self.exp_id} starting'
        response.experiment_id, response.results_dir = self.exp_id, folder
        return response

    def _experiment_config(self, request):
        """Merge: node config (or, to resume, the folder's config.yaml), config_yaml, the request's fields."""
        folder = request.results_dir
        snapshot = os.path.join(folder, 'config.yaml') if folder else ''
        if snapshot and os.path.exists(snapshot):
            with open(snapshot) as f:
                raw = yaml.safe_load(f)
        else:
            raw = load_config(self.config_path).raw
        over = {}
        if request.config_yaml.strip():
            try:
                over = yaml.safe_load(request.config_yaml)
            except yaml.YAMLError as e:
                raise ValueError(f'config_yaml is not valid YAML: {str(e).splitlines()[0]}') from None
            if not isinstance(over, dict):
                raise ValueError('config_yaml must be a YAML mapping of config sections')
        raw = merge(raw, over)
        exp = dict(raw.get('experiment') or {})
        if request.algorithm:
            exp['algorithm'] = request.algorithm
        if request.budget:
            exp['budget'] = int(request.budget)
        if request.situations:
            exp['situations'] = int(request.situations)
        if request.seed:
            exp['seed'] = int(request.seed)
        raw['experiment'] = exp
        cfg = config_from_dict(raw)
        if not folder:
            folder = runner.new_folder(cfg.experiment.results_root, cfg.experiment.algorithm, cfg.experiment.seed)
        return cfg, os.path.abspath(folder)

    def _prepare(self):
        """Sample (or read back) the situations, then open the experiment folder (worker thread)."""
        from mtmb_ros.experiment import situations as sits
        try:
            cfg = self.cfg
            if cfg.experiment.family == 'talos':
                cache = os.path.join(cfg.experiment.results_root, '.situations')
                core = sits.talos_situations(cfg, cache_dir=cache, progress=lambda i, n: self.set_message(
                    f'situation {i}/{n} prepared'))
                msgs = [convert.situation_to_msg(s) for s in core]
                meta = [s.describe() for s in core]
            else:
                meta = sits.analytic_meta(cfg)
                msgs = [convert.analytic_situation_msg(i, cfg.experiment.situation_seed)
                        for i in range(cfg.experiment.situations)]
            exp = runner.Experiment(self.results_dir, cfg, meta)
            self.prepared = (exp, msgs)
        except Exception as e:     # noqa: B902 (any failure becomes the experiment's status, not a dead node)
            self.prepared = e

    def _begin(self):
        if isinstance(self.prepared, Exception):
            e, self.prepared = self.prepared, None
            self.phase = IDLE
            self.set_state(ExperimentStatus.STATE_FAILED, f'could not start: {e}')
            return
        self.exp, self.situation_msgs = self.prepared
        self.prepared = None
        self.phase = RUNNING
        resumed = f' (resumed after {self.exp.resumed} evaluations)' if self.exp.resumed else ''
        self.set_state(ExperimentStatus.STATE_RUNNING, f'running on {len(self.workers)} worker(s){resumed}')
        self.get_logger().info(f'experiment {self.exp_id}: {self.exp.spec.algorithm}, budget '
                               f'{self.exp.alg.budget}, {len(self.exp.tasks)} tasks{resumed}')
        self.dispatch()

    def finish(self, state=None):
        """Write the final results (in a thread: plots take seconds) and go idle."""
        exp = self.exp
        for w in self.workers.values():
            w.ask, w.episode = None, None
        self.phase = STOPPING
        self.set_state(ExperimentStatus.STATE_STOPPING, 'writing results')

        def write():
            try:
                summary = exp.finish(state)
                st = ExperimentStatus.STATE_DONE if summary['state'] == runner.STATE_DONE else \
                    ExperimentStatus.STATE_IDLE
                msg = (f"{summary['state']}: {summary['evaluations']} evaluations, "
                       f"{summary['tasks_solved_pct']:.1f}% tasks solved, "
                       f"{summary['solutions_per_solved_task']:.2f} solutions per solved task")
            except Exception as e:     # noqa: B902
                st, msg = ExperimentStatus.STATE_FAILED, f'writing results failed: {e}'
            self.final = (st, msg)
        self.final = None
        threading.Thread(target=write, daemon=True).start()

    def _finished(self):
        """Go idle once the results are written (from tick, on the executor's thread)."""
        st, msg = self.final
        self.final, self.phase = None, IDLE
        self.publish_progress(force=True)
        self.set_state(st, msg)
        self.get_logger().info(f'experiment {self.exp_id}: {msg}')

    def fail(self, why):
        self.get_logger().error(why)
        if self.exp is not None:
            for w in self.workers.values():
                self._take_back(w, 'experiment failed')
            self.exp.finish(runner.STATE_STOPPED, plots=False)
        self.phase = IDLE
        self.set_state(ExperimentStatus.STATE_FAILED, why)

    def on_stop(self, request, response):
        if self.phase == RUNNING:
            for w in self.workers.values():
                self._take_back(w, 'experiment stopped')
            self.finish(runner.STATE_STOPPED)
            response.success, response.message = True, f'stopping {self.exp_id}; results in {self.results_dir}'
        elif self.phase == PREPARING:
            response.success, response.message = False, 'the experiment is preparing its situations; try again'
        else:
            response.success, response.message = False, f'no experiment is running ({self.phase})'
        return response

    def destroy_node(self):
        """On shutdown (Ctrl-C, SIGTERM), leave a running experiment's folder complete and resumable."""
        if self.phase == RUNNING and self.exp is not None:
            try:
                self.exp.finish(runner.STATE_STOPPED, plots=False)
            except Exception as e:     # noqa: B902 (the log itself is already complete)
                self.get_logger().error(f'could not write the final summary: {e}')
        super().destroy_node()

    # -- status -------------------------------------------------------------------------------------------
    def progress_msg(self):
        m = ExperimentProgress(experiment_id=self.exp_id)
        if self.exp is not None:
            p = self.exp.progress()
            m.algorithm = self.exp.spec.algorithm
            m.evaluations, m.budget, m.tasks = p['evaluations'], p['budget'], p['tasks']
            m.tasks_solved, m.tasks_solved_pct = p['tasks_solved'], p['tasks_solved_pct']
            m.solutions_per_solved_task = p['solutions_per_solved_task']
            m.evaluations_per_second = p['evaluations_per_second']
        return m

    def publish_progress(self, force=False):
        if self.phase == RUNNING or force:
            self.pub_progress.publish(self.progress_msg())

    def status_msg(self):
        return ExperimentStatus(state=self.state, message=self.message, results_dir=self.results_dir,
                                progress=self.progress_msg())

    def set_state(self, state, message):
        self.state, self.message = state, message
        self.publish_status()

    def set_message(self, message):
        self.message = message

    def publish_status(self):
        self.pub_status.publish(self.status_msg())

    def on_status(self, request, response):
        response.status = self.status_msg()
        return response


def result_from_msg(m):
    """Return the result dict of an EpisodeResult message (what Experiment.record takes)."""
    reached = {}
    if m.right_reached:
        reached['right'] = (m.right_contact.x, m.right_contact.z)
    if m.left_reached:
        reached['left'] = (m.left_contact.x, m.left_contact.z)
    return {'fitness': m.fitness, 'status': m.status, 'cells': list(m.cells) if len(m.cells) else None,
            'reached': reached, 'events': list(m.events), 'wall_time': m.wall_time, 'episode': m.episode}


def main(args=None):
    """Run the optimizer node."""
    spinning.run([OptimizerNode], args)


if __name__ == '__main__':
    main()
