"""``mtmb up`` / ``mtmb demo`` / ``mtmb run``: start nodes as child processes and supervise them.

What ``up`` starts is data: a list of :class:`NodeSpec` (executable, namespace, node name, ROS arguments,
parameters, or an explicit command line). :func:`plan_nodes` builds it from the ``launch:`` section of the
config, or, without one, from the node registry (:mod:`mtmb_ros.cli.nodes`)::

    launch:
      workers: 2                 # default for --workers
      timeout: 30                # s to wait for each node on the graph
      restarts: 5                # a node that dies is restarted at most this many times
      restart_delay: 1.0         # s before the first restart, doubled at each one (at most 30 s)
      nodes:
        - {executable: optimizer_node}
        - {executable: worker, per_worker: true}                   # /worker_0/worker, /worker_1/worker
        - {executable: sim_node, namespace: /test, parameters: {rate: 100.0}}
        - {executable: probe, cmd: [python3, probe.py], nodes: [probe]}   # any command (tests)

Without ``launch.nodes``: every registered node once in ``/`` (the optimizer), except the per-worker ones
(:data:`WORKER_NODES`), started in each ``/worker_<i>`` namespace, and :data:`NOT_BY_DEFAULT`; when a ``worker``
node (the composition) exists, ``sim_node`` and ``wbc_node`` are not started separately.

Each child gets its own process group, the project's ROS environment (:mod:`mtmb_ros.ros_env`), a log file
(stdout and stderr) under the log dir, and dies with the launcher (``PR_SET_PDEATHSIG``). ``up`` waits until
every expected node name is on the graph (polling, with a timeout), and supervises from the start: a child that
exits is reported by name and restarted after a back-off
(:class:`RestartPolicy`, ``launch.restarts`` / ``launch.restart_delay``); the others go on. A worker (an entry
with ``per_worker``) restarted too often is given up and the rest goes on; any other node given up stops
everything (exit code 1). Ctrl-C or SIGTERM stops all children (SIGINT, then SIGTERM, then SIGKILL to each
process group, with timeouts).
"""

import ctypes
import dataclasses
import datetime
import os
import signal
import subprocess
import sys
import time

import yaml

from mtmb_ros import ros_env
from mtmb_ros.cli import nodes as node_registry
from mtmb_ros.cli.ros_tools import CliError, full_name, Session

#: Nodes started once per worker namespace (/worker_<i>) by the default plan.
WORKER_NODES = ('worker', 'sim_node', 'wbc_node')
#: Nodes the ``worker`` composition already contains.
COMPOSED_IN_WORKER = ('sim_node', 'wbc_node')
#: Nodes the default plan never starts (test and comparison helpers; start them with ``mtmb run``).
NOT_BY_DEFAULT = ('analytic_worker',)

DEFAULT_TIMEOUT = 30.0
STOP_TIMEOUTS = (('SIGINT', 5.0), ('SIGTERM', 3.0), ('SIGKILL', 2.0))
REPO_DIR = os.path.dirname(node_registry.PACKAGE_DIR)


@dataclasses.dataclass
class NodeSpec:
    """One child process of ``mtmb up``."""

    executable: str
    namespace: str = '/'
    name: str = None            # node name remap (-r __node:=NAME); default: the node's own name
    nodes: list = None          # node names the process creates (default: [name or executable])
    ros_args: list = dataclasses.field(default_factory=list)
    parameters: dict = dataclasses.field(default_factory=dict)
    cmd: list = None            # explicit command instead of the registered executable
    worker: bool = False        # one of the per-worker entries (given up alone when it keeps dying)

    def expected(self):
        """Return the full node names this process should put on the graph."""
        names = self.nodes or [self.name or self.executable]
        return [full_name(n, self.namespace) for n in names]

    @property
    def label(self):
        """Return the name used in messages and the log file name."""
        return full_name(self.name or self.executable, self.namespace)

    def argv(self, registry=None):
        """Return the command line of the child."""
        if self.cmd:
            base = [str(c) for c in self.cmd]
        else:
            registry = node_registry.discover() if registry is None else registry
            if self.executable not in registry:
                raise CliError(unknown_node_message(self.executable, registry))
            base = node_command(self.executable, registry[self.executable])
        ros = ['--ros-args', '-r', f'__ns:={self.namespace}']
        if self.name:
            ros += ['-r', f'__node:={self.name}']
        for key, value in self.parameters.items():
            ros += ['-p', f'{key}:={yaml.safe_dump(value, default_flow_style=True).strip()}'.replace('\n...', '')]
        extra = list(self.ros_args)
        if extra and extra[0] == '--ros-args':
            extra = extra[1:]
        return base + ros + extra


def node_command(executable, entry_point):
    """Return the argv that runs a registered node's entry point 'module:function' with this Python."""
    module, func = entry_point.split(':')
    code = f'import sys; sys.argv[0] = {executable!r}; from {module} import {func}; sys.exit({func}())'
    return [sys.executable, '-c', code]


def unknown_node_message(name, registry):
    """Return the error text for an unknown node, listing the known ones."""
    if not registry:
        return f"unknown node '{name}': mtmb_ros has no nodes yet (none in {node_registry.NODES_DIR})"
    return f"unknown node '{name}'; known nodes: {', '.join(registry)}"


def load_config(path=None):
    """Return the validated config mapping: config/default.yaml merged with the file at ``path`` (if any)."""
    from mtmb_ros.config import config_from_dict, raw_config
    try:
        raw = raw_config(path)
        config_from_dict(raw)
    except ValueError as exc:
        raise CliError(f'config {path or "config/default.yaml"}: {exc}') from None
    return raw


def default_entries(registry, separate=False):
    """Return the launch entries used when the config has no launch.nodes.

    Per worker namespace: the composed ``worker`` (it creates sim_node and wbc_node), or, with ``separate``,
    sim_node and wbc_node as two processes.
    """
    entries = []
    composed = 'worker' in registry and not separate
    for name in registry:
        if (name in COMPOSED_IN_WORKER and composed) or (name == 'worker' and not composed) \
                or name in NOT_BY_DEFAULT:
            continue
        entry = {'executable': name, 'per_worker': name in WORKER_NODES}
        if name == 'worker':
            entry['nodes'] = list(COMPOSED_IN_WORKER)
        entries.append(entry)
    return entries


_ENTRY_KEYS = {'executable', 'namespace', 'name', 'nodes', 'ros_args', 'parameters', 'cmd', 'per_worker'}


def plan_nodes(config=None, workers=None, registry=None, separate=False, config_path=None):
    """Return (specs, skipped): the NodeSpecs to start and the executables skipped as not (yet) existing.

    ``config_path`` is passed to the project's nodes as their ``config`` parameter (unless an entry sets it).
    """
    registry = node_registry.discover() if registry is None else registry
    launch = (config or {}).get('launch') or {}
    entries = launch.get('nodes')
    if entries is None:
        entries = default_entries(registry, separate)
    workers = launch.get('workers', 1) if workers is None else workers
    if not isinstance(workers, int) or workers < 1:
        raise CliError(f'the number of workers must be a positive integer, got {workers!r}')
    specs, skipped = [], []
    for entry in entries:
        if not isinstance(entry, dict) or 'executable' not in entry or set(entry) - _ENTRY_KEYS:
            raise CliError(f'bad launch entry {entry!r}: expected a mapping with executable and any of '
                           f'{", ".join(sorted(_ENTRY_KEYS - {"executable"}))}')
        entry = dict(entry)
        per_worker = entry.pop('per_worker', False)
        if not entry.get('cmd') and entry['executable'] not in registry:
            skipped.append(entry['executable'])
            continue
        base_ns = entry.pop('namespace', '/') or '/'
        if not base_ns.startswith('/'):
            base_ns = '/' + base_ns
        namespaces = [f"{base_ns.rstrip('/')}/worker_{i}" for i in range(workers)] if per_worker else [base_ns]
        for ns in namespaces:
            spec = NodeSpec(namespace=ns, worker=bool(per_worker), **entry)
            if config_path and not spec.cmd and 'config' not in spec.parameters:
                spec.parameters = dict(spec.parameters, config=os.path.abspath(config_path))
            specs.append(spec)
    return specs, skipped


def _pdeathsig():
    # In the child, between fork and exec: die with the launcher even if it is SIGKILLed.
    try:
        ctypes.CDLL('libc.so.6', use_errno=True).prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG = 1
    except (OSError, AttributeError):
        pass


class RestartPolicy:
    """When to restart a child that died.

    After ``delay`` s, doubled at each restart in a row (at most ``max_delay``), at most ``limit`` times; a
    child that stayed up ``stable`` s before it died starts afresh.
    """

    def __init__(self, limit=5, delay=1.0, max_delay=30.0, stable=60.0):
        self.limit, self.delay, self.max_delay, self.stable = limit, delay, max_delay, stable

    def next(self, restarts, started, died):
        """Return (restarts so far, when to restart), or (restarts, None) to give up."""
        if died - started >= self.stable:
            restarts = 0
        if restarts >= self.limit:
            return restarts, None
        return restarts, died + min(self.max_delay, self.delay * 2 ** restarts)


class Child:
    """A running child process of the launcher."""

    def __init__(self, spec, proc, log_path):
        self.spec, self.proc, self.log_path = spec, proc, log_path
        self.started = time.monotonic()
        self.restarts = 0
        self.restart_at = None      # set while it waits for a restart
        self.given_up = False

    def describe_exit(self):
        """Return 'exit code N' or 'signal NAME'."""
        rc = self.proc.returncode
        if rc is not None and rc < 0:
            try:
                return f'signal {signal.Signals(-rc).name}'
            except ValueError:
                return f'signal {-rc}'
        return f'exit code {rc}'


class Launcher:
    """Start, wait for, supervise and stop a list of NodeSpecs."""

    def __init__(self, specs, log_dir=None, timeout=DEFAULT_TIMEOUT, out=None, env=None, registry=None,
                 policy=None):
        self.specs = list(specs)
        self.policy = policy or RestartPolicy()
        stamp = datetime.datetime.now().strftime('%Y%m%d-%H%M%S')
        self.log_dir = os.path.abspath(log_dir or os.path.join('log', f'up-{stamp}-{os.getpid()}'))
        self.timeout = timeout
        self.out = out or sys.stdout
        self.env = ros_env.child_env(env)
        self.registry = registry
        self.children = []
        self.stop_requested = None

    def say(self, text):
        """Print one launcher line."""
        print(f'[mtmb up] {text}', file=self.out, flush=True)

    def start(self):
        """Start every child (own process group, log file, project ROS environment)."""
        os.makedirs(self.log_dir, exist_ok=True)
        self.say(f'{ros_env.describe(self.env)}; logs in {self.log_dir}')
        for spec in self.specs:
            self.children.append(self._spawn(spec))

    def _spawn(self, spec, child=None):
        """Start the process of ``spec`` (a new Child, or ``child`` restarted)."""
        env = dict(self.env, ROS_LOG_DIR=self.log_dir, PYTHONUNBUFFERED='1')
        argv = spec.argv(self.registry)
        log_path = os.path.join(self.log_dir, spec.label.strip('/').replace('/', '.') + '.log')
        with open(log_path, 'ab') as log:
            log.write(f"$ {' '.join(argv)}\n".encode())
            log.flush()
            proc = subprocess.Popen(argv, stdin=subprocess.DEVNULL, stdout=log, stderr=subprocess.STDOUT,
                                    env=env, start_new_session=True, preexec_fn=_pdeathsig)
        if child is None:
            child = Child(spec, proc, log_path)
            self.say(f'started {spec.label} (pid {proc.pid}), log: {log_path}')
        else:
            child.proc, child.started, child.restart_at = proc, time.monotonic(), None
            self.say(f'restarted {spec.label} (pid {proc.pid}, restart {child.restarts} of {self.policy.limit})')
        return child

    def check_children(self, now=None):
        """Restart the children that died, when their back-off is over; return a child given up that is fatal.

        A worker given up is left out and the rest goes on; any other node given up is fatal (returned).
        """
        now = time.monotonic() if now is None else now
        for c in self.children:
            if c.given_up or c.proc.poll() is None:
                continue
            if c.restart_at is None:
                self.report_death(c)
                c.restarts, c.restart_at = self.policy.next(c.restarts, c.started, now)
                if c.restart_at is None:
                    c.given_up = True
                    self.say(f'giving up {c.spec.label} after {c.restarts} restart(s)'
                             + ('; the other nodes go on' if c.spec.worker else ''))
                    if not c.spec.worker:
                        return c
                    continue
                self.say(f'restarting {c.spec.label} in {c.restart_at - now:.1f} s')
            if now >= c.restart_at and not self.stop_requested:
                c.restarts += 1
                self._spawn(c.spec, c)
        return None

    def report_death(self, child):
        """Say which node died, how, and where its log is."""
        self.say(f'node {child.spec.label} (pid {child.proc.pid}) died with {child.describe_exit()}; '
                 f'see {child.log_path}')

    def wait_ready(self, session):
        """Wait until every expected node is on the graph; return None, or the child that died meanwhile."""
        pending = {name: c for c in self.children for name in c.spec.expected()}
        end = time.monotonic() + self.timeout
        while pending:
            if self.stop_requested:
                return None
            # A node that dies before it is up is restarted like any other (whether it was seen up first
            # depends on the machine's load); a worker given up is no longer waited for.
            fatal = self.check_children()
            if fatal is not None:
                return fatal
            for name in [n for n, c in pending.items() if c.given_up]:
                del pending[name]
            if time.monotonic() >= end:
                missing = ', '.join(sorted(pending))
                logs = ', '.join(sorted({c.log_path for c in pending.values()}))
                raise CliError(f'node(s) {missing} not on the graph after {self.timeout:g} s; see {logs}')
            session.executor.spin_once(timeout_sec=0.05)
            present = set(session.node_names(include_hidden=True))
            for name in [n for n in pending if n in present]:
                child = pending.pop(name)
                self.say(f'{name} is up (pid {child.proc.pid})')
        return None

    def supervise(self, duration=None):
        """Block until a stop request, the duration, or a fatal death (returned); restart the others."""
        end = None if duration is None else time.monotonic() + duration
        while not self.stop_requested:
            fatal = self.check_children()
            if fatal is not None:
                return fatal
            if end is not None and time.monotonic() >= end:
                return None
            time.sleep(0.05)
        return None

    def stop(self):
        """Stop every child's process group: SIGINT, then SIGTERM, then SIGKILL, each with a timeout."""
        for sig_name, wait in STOP_TIMEOUTS:
            alive = [c for c in self.children if _group_alive(c.proc)]
            if not alive:
                break
            if sig_name != 'SIGINT':
                self.say(f"still running, sending {sig_name}: {', '.join(c.spec.label for c in alive)}")
            for c in alive:
                _signal_group(c.proc, getattr(signal, sig_name))
            end = time.monotonic() + wait
            while time.monotonic() < end and any(_group_alive(c.proc) for c in alive):
                time.sleep(0.02)
        for c in self.children:
            try:
                c.proc.wait(timeout=1.0)
            except subprocess.TimeoutExpired:
                pass

    def _run_interruptible(self, on_ready):
        """Run ``on_ready(self)``; Ctrl-C or SIGTERM interrupts it (then the nodes are stopped as usual)."""
        def interrupt(signum, _frame):
            self.stop_requested = signal.Signals(signum).name
            raise KeyboardInterrupt
        saved = {s: signal.signal(s, interrupt) for s in (signal.SIGINT, signal.SIGTERM)}
        # Children are supervised meanwhile (restarted) by a thread; a fatal death ends the run afterwards.
        import threading
        done, fatal = threading.Event(), []

        def watch():
            while not done.wait(0.1):
                if not fatal:
                    dead = self.check_children()
                    if dead is not None:
                        fatal.append(dead)
        watcher = threading.Thread(target=watch, daemon=True)
        watcher.start()
        try:
            on_ready(self)
        except KeyboardInterrupt:
            self.stop_requested = self.stop_requested or 'SIGINT'
        finally:
            done.set()
            watcher.join()
            for s, handler in saved.items():
                signal.signal(s, handler)
        return fatal[0] if fatal else None

    def run(self, duration=None, on_ready=None):
        """Start, wait, supervise until Ctrl-C/SIGTERM/duration/death, stop; return the exit code."""
        previous = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)}

        def request_stop(signum, _frame):
            self.stop_requested = signal.Signals(signum).name
        for s in previous:
            signal.signal(s, request_stop)
        code = 0
        try:
            self.start()
            if not self.children:
                self.say('no nodes to start')
            with Session(f'_mtmb_up_{os.getpid()}') as session:
                dead = self.wait_ready(session)
                if dead is None and not self.stop_requested:
                    self.say(f'all {len(self.children)} node(s) are up; Ctrl-C stops them')
                    if on_ready is not None:
                        dead = self._run_interruptible(on_ready)
                    if dead is None and not self.stop_requested:
                        dead = self.supervise(duration)
            if dead is not None:
                self.say('stopping the other nodes')
                code = 1
            elif self.stop_requested:
                self.say(f'{self.stop_requested} received: stopping the nodes')
        except BaseException:
            code = 1
            raise
        finally:
            self.stop()
            self.say(f'stopped {len(self.children)} node(s)' + (' after a failure' if code else ''))
            for s, handler in previous.items():
                signal.signal(s, handler)
        return code


def _signal_group(proc, sig):
    try:
        os.killpg(proc.pid, sig)
    except (ProcessLookupError, PermissionError):
        pass


def _group_alive(proc):
    """Return True while the child or any process of its group is alive (reaps the child)."""
    proc.poll()
    try:
        os.killpg(proc.pid, 0)
        return True
    except ProcessLookupError:
        return False
    except PermissionError:
        return True


def launcher_from_args(args):
    """Return a Launcher for the parsed ``up``/``demo`` arguments, and the skipped executables."""
    config = load_config(args.config)
    specs, skipped = plan_nodes(config, args.workers, separate=getattr(args, 'separate', False),
                                config_path=args.config)
    launch = config.get('launch') or {}
    timeout = getattr(args, 'timeout', None) or launch.get('timeout', DEFAULT_TIMEOUT)
    policy = RestartPolicy(limit=launch.get('restarts', 5), delay=launch.get('restart_delay', 1.0))
    return Launcher(specs, log_dir=args.log_dir, timeout=timeout, out=getattr(args, 'out', None),
                    policy=policy), skipped


def cmd_up(args):
    """mtmb up [--config FILE] [--workers N] [--log-dir DIR] [--timeout S] [--duration S]."""
    launcher, skipped = launcher_from_args(args)
    if skipped:
        launcher.say(f"not started (no such node yet): {', '.join(skipped)}")
    return launcher.run(duration=args.duration)


def pin_optimizer_to_plan(specs):
    """Make the plan's optimizer use only the plan's workers (not others that share the ROS domain)."""
    workers = sorted({spec.namespace for spec in specs if spec.executable in ('worker', 'sim_node')})
    for spec in specs:
        if spec.executable == 'optimizer_node' and 'workers' not in spec.parameters and workers:
            spec.parameters = dict(spec.parameters, workers=workers)
    return workers


def demo_config_path():
    """``config/demo.yaml`` of the source tree or of the installed package."""
    from mtmb_ros.config import default_config_path
    return os.path.join(os.path.dirname(default_config_path()), 'demo.yaml')


def cmd_demo(args):
    """mtmb demo: start the workers and the optimizer, show the graph, run a small experiment, stop everything.

    The experiment is the ``experiment`` section of the config (``config/demo.yaml`` by default): it runs
    through the optimizer's ``start_experiment`` service, with progress from ``experiment_progress``, and
    writes its results folder (log, archives, summary, plots).
    """
    from mtmb_ros.cli import experiment, ros_tools
    if not args.config:
        args.config = demo_config_path()
    launcher, skipped = launcher_from_args(args)
    if skipped:
        launcher.say(f"not started (no such node yet): {', '.join(skipped)}")
    pin_optimizer_to_plan(launcher.specs)     # a demo is reproducible: only its own workers
    outcome = {'code': 0}

    def show(_launcher):
        out = launcher.out
        for argv in (['node', 'list'], ['topic', 'list', '-t'], ['service', 'list']):
            # In a process of its own, as a user would type it (a fresh participant discovers the whole graph).
            print(f'\n$ mtmb {" ".join(argv)}', file=out, flush=True)
            done = subprocess.run([sys.executable, '-m', 'mtmb_ros.cli.main'] + argv, env=ros_env.child_env(),
                                  capture_output=True, text=True, timeout=60)
            print((done.stdout + done.stderr).rstrip(), file=out, flush=True)
        optimizers = [spec for spec in launcher.specs if spec.executable == 'optimizer_node']
        if not optimizers:
            launcher.say('no optimizer_node in the plan: nothing to run')
            outcome['code'] = 1
            return
        print('\n$ mtmb experiment start --wait   (the experiment section of '
              f'{os.path.relpath(args.config)})', file=out, flush=True)
        try:
            outcome['code'] = experiment.cmd_start(_Args(
                out=out, algorithm='', budget=0, situations=0, seed=0, config=None, set='', results_dir='',
                wait=True, namespace=optimizers[0].namespace, timeout=60.0))
        except ros_tools.CliError as e:
            print(f'mtmb: error: {e}', file=out, flush=True)
            outcome['code'] = 1
    started = time.time()
    code = launcher.run(duration=0.0, on_ready=show)
    if outcome['code'] == 0:        # then render the best solution found (guarded: never fails the demo)
        from mtmb_ros.cli.render import render_demo_best
        render_demo_best(args.config, since=started, out=launcher.out)
    return code or outcome['code']


class _Args:
    def __init__(self, **kw):
        self.__dict__.update(kw)


def cmd_run(args):
    """mtmb run NODE [args...]: replace this process with the node (like ``ros2 run mtmb_ros NODE``)."""
    registry = node_registry.discover()
    if args.node not in registry:
        raise CliError(unknown_node_message(args.node, registry))
    argv = node_command(args.node, registry[args.node]) + list(args.node_args)
    sys.stdout.flush()
    os.execve(argv[0], argv, ros_env.child_env())
