"""The graph session shared by the ROS commands of ``mtmb`` (node, topic, service, param, experiment, up).

:class:`Session` is an rclpy context of its own with one hidden node and an executor, so that a command can
also run in-process (tests do); :func:`call_service` makes one checked service call in it. Commands report bad
input by raising :class:`CliError` (``mtmb`` prints it as one line) and print through :func:`emit` (to the
``out`` stream of the parsed arguments, stdout by default). The ROS environment must be set before this module
is imported (``mtmb_ros.ros_env.apply()``; the ``mtmb`` script does it).
"""

import argparse
import os
import sys
import time
from typing import Any, Callable, Dict, List, Optional, Sequence, Tuple

import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.signals import SignalHandlerOptions

from mtmb_ros import msg_yaml

#: The graph as names -> types (topics or services).
Names = Dict[str, List[str]]


class CliError(Exception):
    """Bad input or an unavailable graph entity: ``mtmb`` prints ``mtmb: error: <message>`` and exits 1."""


#: How long list commands let discovery run: they stop once the graph is unchanged for SETTLE seconds.
MIN_DISCOVERY = 1.0
SETTLE = 1.0


def full_name(name: str, namespace: str) -> str:
    """Return the fully qualified node name ('/ns/name')."""
    return namespace.rstrip('/') + '/' + name


def is_hidden(name: str) -> bool:
    """Return True for a hidden name (one of its tokens starts with '_'), like ros2's filters."""
    return any(token.startswith('_') for token in name.split('/'))


def absolute(name: str) -> str:
    """Return a topic/service/node name with a leading '/'."""
    return name if name.startswith('/') else '/' + name


class Session:
    """An rclpy context with one hidden node and an executor, closed with the ``with`` block."""

    def __init__(self, name: Optional[str] = None) -> None:
        self.context = Context()
        rclpy.init(args=[], context=self.context, signal_handler_options=SignalHandlerOptions.NO)
        try:
            self.node = rclpy.create_node(name or f'_mtmb_cli_{os.getpid()}', context=self.context,
                                          start_parameter_services=False, enable_rosout=False)
            self.executor = SingleThreadedExecutor(context=self.context)
            self.executor.add_node(self.node)
        except BaseException:
            self.context.try_shutdown()
            raise

    def __enter__(self) -> 'Session':
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def close(self) -> None:
        """Destroy the node and shut the context down (idempotent)."""
        if self.context.ok():
            self.executor.shutdown()
            self.node.destroy_node()
            self.context.try_shutdown()

    def spin_for(self, seconds: float) -> None:
        """Process callbacks for the given time."""
        end = time.monotonic() + seconds
        while True:
            left = end - time.monotonic()
            if left <= 0:
                return
            self.executor.spin_once(timeout_sec=min(left, 0.05))

    def spin_until(self, predicate: Callable[[], Any], timeout: float, step: float = 0.05) -> bool:
        """Process callbacks until predicate() is true (return True) or timeout seconds pass (return False)."""
        end = time.monotonic() + timeout
        while not predicate():
            left = end - time.monotonic()
            if left <= 0:
                return bool(predicate())
            self.executor.spin_once(timeout_sec=min(left, step))
        return True

    def others_discovered(self) -> bool:
        """Return True once another node is on the graph and each other node's publishers are known.

        Node names (from ros_discovery_info) and endpoints arrive separately; every rclpy node publishes at
        least /parameter_events or /rosout, so a node without known publishers is still being discovered.
        """
        own = full_name(self.node.get_name(), self.node.get_namespace())
        others = [(n, ns) for n, ns in self.node.get_node_names_and_namespaces() if full_name(n, ns) != own]
        for name, ns in others:
            try:
                if not self.node.get_publisher_names_and_types_by_node(name, ns):
                    return False
            except Exception:  # the node vanished meanwhile (rclpy raises NodeNameNonExistentError)
                return False
        return bool(others)

    def snapshot(self) -> Tuple[List[str], Names, Names]:
        """Return the whole graph as comparable data (nodes, topics, services)."""
        return (self.node_names(include_hidden=True), self.topics(), self.services())

    def settled(self, fetch: Callable[[], Any], timeout: float, expect: Sequence[str] = ()) -> Any:
        """Return the fetched names once discovery has settled and the nodes of ``expect`` are up, or at timeout.

        Settled: after at least MIN_DISCOVERY s, other nodes and their endpoints have been seen and the graph has
        not changed for SETTLE s (participants arrive one by one, up to about a second apart here: with a 0.25 s
        settle, `node list` missed some of 3 worker and optimizer processes in 2 of 3 runs). On an empty graph
        this takes the whole timeout.
        """
        start = time.monotonic()
        last, since = self.snapshot(), start
        while True:
            now = time.monotonic()
            if now - start >= timeout or (now - start >= MIN_DISCOVERY and now - since >= SETTLE
                                          and self.others_discovered()
                                          and set(expect) <= set(self.node_names(include_hidden=True))):
                return fetch()
            self.executor.spin_once(timeout_sec=0.05)
            value = self.snapshot()
            if value != last:
                last, since = value, time.monotonic()

    # Graph queries -----------------------------------------------------------------------------------------
    def node_names(self, include_hidden: bool = False) -> List[str]:
        """Return the sorted full names of the nodes on the graph."""
        names = {full_name(n, ns) for n, ns in self.node.get_node_names_and_namespaces()}
        if not include_hidden:
            names = {n for n in names if not n.rsplit('/', 1)[-1].startswith('_')}
        return sorted(names)

    def topics(self, include_hidden: bool = True) -> Names:
        """Return {topic: [types]} of the graph."""
        return {n: list(t) for n, t in self.node.get_topic_names_and_types()
                if include_hidden or not is_hidden(n)}

    def services(self, include_hidden: bool = True) -> Names:
        """Return {service: [types]} of the graph."""
        return {n: list(t) for n, t in self.node.get_service_names_and_types()
                if include_hidden or not is_hidden(n)}


def call_service(s: Session, service: str, srv_cls: Any, request: Any, timeout: float) -> Any:
    """Call service with request in session s; return the response or raise CliError."""
    srv_type = msg_yaml.type_name_of(srv_cls)
    end = time.monotonic() + timeout
    if not s.spin_until(lambda: service in s.services(), timeout):
        raise CliError(f"service '{service}' is not available (waited {timeout:g} s)")
    types = s.services()[service]
    if srv_type not in types:
        raise CliError(f"service '{service}' has type {', '.join(types)}, not {srv_type}")
    client = s.node.create_client(srv_cls, service)
    try:
        if not s.spin_until(client.service_is_ready, max(0.0, end - time.monotonic())):
            raise CliError(f"service '{service}' did not become ready within {timeout:g} s")
        # A request sent the instant the server is matched can lose its response (the server's response writer
        # may not be matched with our reader yet): let discovery settle briefly.
        s.spin_for(min(0.2, max(0.0, end - time.monotonic())))
        future = client.call_async(request)
        if not s.spin_until(future.done, max(0.0, end - time.monotonic())):
            raise CliError(f"no response from '{service}' within {timeout:g} s")
        if future.exception() is not None:
            raise CliError(f"call to '{service}' failed: {future.exception()}")
        return future.result()
    finally:
        s.node.destroy_client(client)


# Helpers of the command modules -------------------------------------------------------------------------------
def add_spin_time(p: argparse.ArgumentParser, default: float = 3.5) -> None:
    """Add ``--spin-time`` (how long a list command lets discovery run at most) and ``--wait-for NODE``."""
    p.add_argument('--spin-time', type=float, default=default,
                   help='max seconds to let discovery run (stops earlier once the graph is stable)')
    p.add_argument('--wait-for', action='append', default=[], metavar='NODE',
                   help='also wait (within --spin-time) until this node is on the graph; repeatable')


def emit(args: argparse.Namespace, *parts: Any, **kw: Any) -> None:
    """Print a line of a command's output to ``args.out`` (stdout when it is None or absent)."""
    print(*parts, file=getattr(args, 'out', None) or sys.stdout, flush=True, **kw)


def notice(text: str) -> None:
    """Print a one-line notice on stderr (what a command is waiting for), apart from its output."""
    print(f'mtmb: {text}', file=sys.stderr, flush=True)


def print_names(args: argparse.Namespace, fetch: Callable[[Session], Names], count: bool) -> int:
    """Print the settled graph names of ``fetch`` (name -> types, with ``args.show_types``) or their number."""
    with Session() as s:
        named = s.settled(lambda: fetch(s), args.spin_time, getattr(args, 'wait_for', ()))
    if count:
        emit(args, len(named))
        return 0
    for name in sorted(named):
        emit(args, f"{name} [{', '.join(named[name])}]" if args.show_types else name)
    return 0
