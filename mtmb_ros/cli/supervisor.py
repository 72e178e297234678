"""The children of ``mtmb up``: started, waited for on the graph, supervised (restarted) and stopped.

Each child gets its own process group, the project's ROS environment (:mod:`mtmb_ros.ros_env`), a log file
(stdout and stderr) under the log dir, and dies with the launcher (``PR_SET_PDEATHSIG``). :class:`Launcher`
waits until every expected node name is on the graph (polling, with a timeout), and supervises from the start:
a child that exits is reported by name and restarted after a back-off (:class:`RestartPolicy`,
``launch.restarts`` / ``launch.restart_delay``); the others go on. A worker (an entry with ``per_worker``)
restarted too often is given up and the rest goes on; any other node given up stops everything (exit code 1).
Ctrl-C or SIGTERM stops all children (SIGINT, then SIGTERM, then SIGKILL to each process group, with timeouts).
Before starting anything it looks at the graph for ``launch.discovery_window`` s: if a node of the plan already
runs on this domain (another ``mtmb up``, a demo), nothing is started. Two launches on one domain would answer
each other's services: a CLI asking its optimizer for the status gets the other one's.
"""

import datetime
import os
import signal
import subprocess
import sys
import threading
import time
from types import FrameType
from typing import Any, Callable, List, Mapping, Optional, Sequence, Set, TextIO, Tuple

from mtmb_ros import ros_env
from mtmb_ros.cli.launch_plan import NodeSpec
from mtmb_ros.cli.ros_tools import CliError, Session
from mtmb_ros.procs import die_with_parent

DEFAULT_TIMEOUT = 30.0
DISCOVERY_WINDOW = 3.0      # s (launch.discovery_window); LOCALHOST discovery takes 0.2-1 s idle, over 1.5 s loaded
STOP_TIMEOUTS = (('SIGINT', 5.0), ('SIGTERM', 3.0), ('SIGKILL', 2.0))


class RestartPolicy:
    """When to restart a child that died.

    After ``delay`` s, doubled at each restart in a row (at most ``max_delay``), at most ``limit`` times; a
    child that stayed up ``stable`` s before it died starts afresh.
    """

    def __init__(self, limit: int = 5, delay: float = 1.0, max_delay: float = 30.0, stable: float = 60.0) -> None:
        self.limit, self.delay, self.max_delay, self.stable = limit, delay, max_delay, stable

    def next(self, restarts: int, started: float, died: float) -> Tuple[int, Optional[float]]:
        """Return (restarts so far, when to restart), or (restarts, None) to give up."""
        if died - started >= self.stable:
            restarts = 0
        if restarts >= self.limit:
            return restarts, None
        return restarts, died + min(self.max_delay, self.delay * 2 ** restarts)


class Child:
    """A running child process of the launcher."""

    def __init__(self, spec: NodeSpec, proc: 'subprocess.Popen[bytes]', log_path: str) -> None:
        self.spec, self.proc, self.log_path = spec, proc, log_path
        self.started = time.monotonic()
        self.restarts = 0
        self.restart_at: Optional[float] = None      # set while it waits for a restart
        self.given_up = False

    def describe_exit(self) -> str:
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

    def __init__(self, specs: Sequence[NodeSpec], log_dir: Optional[str] = None, timeout: float = DEFAULT_TIMEOUT,
                 out: Optional[TextIO] = None, env: Optional[Mapping[str, str]] = None,
                 registry: Optional[Mapping[str, str]] = None, policy: Optional[RestartPolicy] = None,
                 discovery_window: Optional[float] = None) -> None:
        self.specs = list(specs)
        self.discovery_window = DISCOVERY_WINDOW if discovery_window is None else discovery_window
        self.policy = policy or RestartPolicy()
        stamp = datetime.datetime.now().strftime('%Y%m%d-%H%M%S')
        self.log_dir = os.path.abspath(log_dir or os.path.join('log', f'up-{stamp}-{os.getpid()}'))
        self.timeout = timeout
        self.out = out or sys.stdout
        self.env = ros_env.child_env(env)
        self.registry = registry
        self.children: List[Child] = []
        self.stop_requested: Optional[str] = None

    def say(self, text: str) -> None:
        """Print one launcher line."""
        print(f'[mtmb up] {text}', file=self.out, flush=True)

    def start(self) -> None:
        """Start every child (own process group, log file, project ROS environment)."""
        os.makedirs(self.log_dir, exist_ok=True)
        self.say(f'{ros_env.describe(self.env)}; logs in {self.log_dir}')
        for spec in self.specs:
            self.children.append(self._spawn(spec))

    def _spawn(self, spec: NodeSpec, child: Optional[Child] = None) -> Child:
        """Start the process of ``spec`` (a new Child, or ``child`` restarted)."""
        env = ros_env.discovery_role(dict(self.env, ROS_LOG_DIR=self.log_dir, PYTHONUNBUFFERED='1'),
                                     spec.executable in ros_env.GRAPH_READERS)
        argv = spec.argv(self.registry)
        log_path = os.path.join(self.log_dir, spec.label.strip('/').replace('/', '.') + '.log')
        with open(log_path, 'ab') as log:
            log.write(f"$ {' '.join(argv)}\n".encode())
            log.flush()
            proc = subprocess.Popen(argv, stdin=subprocess.DEVNULL, stdout=log, stderr=subprocess.STDOUT,
                                    env=env, start_new_session=True, preexec_fn=die_with_parent)
        if child is None:
            child = Child(spec, proc, log_path)
            self.say(f'started {spec.label} (pid {proc.pid}), log: {log_path}')
        else:
            child.proc, child.started, child.restart_at = proc, time.monotonic(), None
            self.say(f'restarted {spec.label} (pid {proc.pid}, restart {child.restarts} of {self.policy.limit})')
        return child

    def check_children(self, now: Optional[float] = None) -> Optional[Child]:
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

    def report_death(self, child: Child) -> None:
        """Say which node died, how, and where its log is."""
        self.say(f'node {child.spec.label} (pid {child.proc.pid}) died with {child.describe_exit()}; '
                 f'see {child.log_path}')

    def check_free(self, session: Session, window: Optional[float] = None) -> None:
        """Raise CliError if a node of the plan is already on the graph (those seen within ``window`` s)."""
        window = self.discovery_window if window is None else window
        expected = {name for spec in self.specs for name in spec.expected()}
        taken: Set[str] = set()

        def all_seen() -> bool:     # the whole window unless every name is taken: the message names them all
            taken.update(expected.intersection(session.node_names(include_hidden=True)))
            return taken == expected
        session.spin_until(all_seen, window)
        if taken:
            raise CliError(
                f"node(s) {', '.join(sorted(taken))} already run on ROS_DOMAIN_ID="
                f"{self.env.get('ROS_DOMAIN_ID', '')} (another `mtmb up` or demo?): stop them, or start this one "
                'with another ROS_DOMAIN_ID (and use that domain for its CLI commands)')

    def wait_ready(self, session: Session) -> Optional[Child]:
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

    def supervise(self, duration: Optional[float] = None) -> Optional[Child]:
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

    def stop(self) -> None:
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

    def _run_interruptible(self, on_ready: Callable[['Launcher'], Any]) -> Optional[Child]:
        """Run ``on_ready(self)``; Ctrl-C or SIGTERM interrupts it (then the nodes are stopped as usual)."""
        def interrupt(signum: int, _frame: Optional[FrameType]) -> None:
            self.stop_requested = signal.Signals(signum).name
            raise KeyboardInterrupt
        saved = {s: signal.signal(s, interrupt) for s in (signal.SIGINT, signal.SIGTERM)}
        # Children are supervised meanwhile (restarted) by a thread; a fatal death ends the run afterwards.
        done = threading.Event()
        fatal: List[Child] = []

        def watch() -> None:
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

    def run(self, duration: Optional[float] = None, on_ready: Optional[Callable[['Launcher'], Any]] = None) -> int:
        """Start, wait, supervise until Ctrl-C/SIGTERM/duration/death, stop; return the exit code."""
        previous = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)}

        def request_stop(signum: int, _frame: Optional[FrameType]) -> None:
            self.stop_requested = signal.Signals(signum).name
        for s in previous:
            signal.signal(s, request_stop)
        code = 0
        try:
            with Session(f'_mtmb_up_{os.getpid()}') as session:
                self.check_free(session)
                self.start()
                if not self.children:
                    self.say('no nodes to start')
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


def _signal_group(proc: 'subprocess.Popen[bytes]', sig: int) -> None:
    try:
        os.killpg(proc.pid, sig)
    except (ProcessLookupError, PermissionError):
        pass


def _group_alive(proc: 'subprocess.Popen[bytes]') -> bool:
    """Return True while the child or any process of its group is alive (reaps the child)."""
    proc.poll()
    try:
        os.killpg(proc.pid, 0)
        return True
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
