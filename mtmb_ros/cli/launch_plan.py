"""What ``mtmb up`` starts: a plan, a list of :class:`NodeSpec`, built from the config or the node registry.

A :class:`NodeSpec` is data: executable, namespace, node name, ROS arguments, parameters, or an explicit command
line. :func:`plan_nodes` builds the list from the ``launch:`` section of the config, or, without one, from the
node registry (:mod:`mtmb_ros.cli.nodes`)::

    launch:
      workers: 2                 # default for --workers
      timeout: 30                # s to wait for each node on the graph
      restarts: 5                # a node that dies is restarted at most this many times
      restart_delay: 1.0         # s before the first restart, doubled at each one (at most 30 s)
      discovery_window: 3.0      # s to look for the plan's nodes already running on the domain
      nodes:
        - {executable: optimizer_node}
        - {executable: worker, per_worker: true}                   # /worker_0/worker, /worker_1/worker
        - {executable: sim_node, namespace: /test, parameters: {rate: 100.0}}
        - {executable: probe, cmd: [python3, probe.py], nodes: [probe]}   # any command (tests)

Without ``launch.nodes``: every registered node once in ``/`` (the optimizer), except the per-worker ones
(:data:`WORKER_NODES`), started in each ``/worker_<i>`` namespace, and :data:`NOT_BY_DEFAULT`; when a ``worker``
node (the composition) exists, ``sim_node`` and ``wbc_node`` are not started separately.
"""

import dataclasses
import os
import sys
from typing import Any, Dict, List, Mapping, Optional, Sequence, Tuple

import yaml

from mtmb_ros.cli import nodes as node_registry
from mtmb_ros.cli.ros_tools import CliError, full_name
from mtmb_ros.launch_config import LaunchEntry

#: Nodes started once per worker namespace (/worker_<i>) by the default plan.
WORKER_NODES = ('worker', 'sim_node', 'wbc_node')
#: Nodes the ``worker`` composition already contains.
COMPOSED_IN_WORKER = ('sim_node', 'wbc_node')
#: Nodes the default plan never starts (start them with ``mtmb run`` or a ``launch.nodes`` entry): the
#: analytic test worker, and reflex_node, which needs a trained model file (``-p model:=FILE``).
NOT_BY_DEFAULT = ('analytic_worker', 'reflex_node')


@dataclasses.dataclass
class NodeSpec:
    """One child process of ``mtmb up``."""

    executable: str
    namespace: str = '/'
    name: Optional[str] = None          # node name remap (-r __node:=NAME); default: the node's own name
    nodes: Optional[List[str]] = None   # node names the process creates (default: [name or executable])
    ros_args: List[str] = dataclasses.field(default_factory=list)
    parameters: Dict[str, Any] = dataclasses.field(default_factory=dict)
    cmd: Optional[List[Any]] = None     # explicit command instead of the registered executable
    worker: bool = False        # one of the per-worker entries (given up alone when it keeps dying)
    ros: bool = True            # a ROS process: gets --ros-args (namespace, name, parameters)

    def expected(self) -> List[str]:
        """Return the full node names this process should put on the graph."""
        names = self.nodes if self.nodes is not None else [self.name or self.executable]
        return [full_name(n, self.namespace) for n in names]

    @property
    def label(self) -> str:
        """Return the name used in messages and the log file name."""
        return full_name(self.name or self.executable, self.namespace)

    def argv(self, registry: Optional[Mapping[str, str]] = None) -> List[str]:
        """Return the command line of the child."""
        if self.cmd:
            base = [str(c) for c in self.cmd]
        else:
            registry = node_registry.discover() if registry is None else registry
            if self.executable not in registry:
                raise CliError(unknown_node_message(self.executable, registry))
            base = node_command(self.executable, registry[self.executable])
        if not self.ros:
            return base
        ros = ['--ros-args', '-r', f'__ns:={self.namespace}']
        if self.name:
            ros += ['-r', f'__node:={self.name}']
        for key, value in self.parameters.items():
            ros += ['-p', f'{key}:={yaml.safe_dump(value, default_flow_style=True).strip()}'.replace('\n...', '')]
        extra = list(self.ros_args)
        if extra and extra[0] == '--ros-args':
            extra = extra[1:]
        return base + ros + extra


def node_command(executable: str, entry_point: str) -> List[str]:
    """Return the argv that runs a registered node's entry point 'module:function' with this Python."""
    module, func = entry_point.split(':')
    code = f'import sys; sys.argv[0] = {executable!r}; from {module} import {func}; sys.exit({func}())'
    return [sys.executable, '-c', code]


def unknown_node_message(name: str, registry: Mapping[str, str]) -> str:
    """Return the error text for an unknown node, listing the known ones."""
    if not registry:
        return f"unknown node '{name}': mtmb_ros has no nodes yet (none in {node_registry.NODES_DIR})"
    return f"unknown node '{name}'; known nodes: {', '.join(registry)}"


def load_config(path: Optional[str] = None) -> Dict[str, Any]:
    """Return the validated config mapping: config/default.yaml merged with the file at ``path`` (if any)."""
    from mtmb_ros.config import config_from_dict, raw_config
    try:
        raw = raw_config(path)
        config_from_dict(raw)
    except ValueError as exc:
        raise CliError(f'config {path or "config/default.yaml"}: {exc}') from None
    return raw


def default_entries(registry: Mapping[str, str], separate: bool = False) -> List[LaunchEntry]:
    """Return the launch entries used when the config has no launch.nodes.

    Per worker namespace: the composed ``worker`` (it creates sim_node and wbc_node), or, with ``separate``,
    sim_node and wbc_node as two processes.
    """
    entries: List[LaunchEntry] = []
    composed = 'worker' in registry and not separate
    for name in registry:
        if (name in COMPOSED_IN_WORKER and composed) or (name == 'worker' and not composed) \
                or name in NOT_BY_DEFAULT:
            continue
        entry: LaunchEntry = {'executable': name, 'per_worker': name in WORKER_NODES}
        if name == 'worker':
            entry['nodes'] = list(COMPOSED_IN_WORKER)
        entries.append(entry)
    return entries


_ENTRY_KEYS = {'executable', 'namespace', 'name', 'nodes', 'ros_args', 'parameters', 'cmd', 'per_worker'}


def plan_nodes(config: Optional[Mapping[str, Any]] = None, workers: Optional[int] = None,
               registry: Optional[Mapping[str, str]] = None, separate: bool = False,
               config_path: Optional[str] = None, workers_only: bool = False,
               prefix: str = '') -> Tuple[List[NodeSpec], List[str]]:
    """Return (specs, skipped): the NodeSpecs to start and the executables skipped as not (yet) existing.

    ``config_path`` is passed to the project's nodes as their ``config`` parameter (unless an entry sets it).
    ``workers_only`` keeps the per-worker entries only (a host of workers, for an optimizer elsewhere);
    ``prefix`` puts the workers in ``<prefix>/worker_<i>`` (each host of one domain needs its own).
    """
    prefix = check_prefix(prefix)
    registry = node_registry.discover() if registry is None else registry
    launch = (config or {}).get('launch') or {}
    entries = launch.get('nodes')
    if entries is None:
        entries = default_entries(registry, separate)
    if workers is None:
        workers = launch.get('workers', 1)
        if not isinstance(workers, int) or workers < 1:
            raise CliError(f'launch.workers must be a positive integer, got {workers!r}')
    if not isinstance(workers, int) or workers < 0:     # --workers 0: this host runs no worker (an optimizer host)
        raise CliError(f'the number of workers must be an integer >= 0, got {workers!r}')
    specs: List[NodeSpec] = []
    skipped: List[str] = []
    for entry in entries:
        if not isinstance(entry, dict) or 'executable' not in entry or set(entry) - _ENTRY_KEYS:
            raise CliError(f'bad launch entry {entry!r}: expected a mapping with executable and any of '
                           f'{", ".join(sorted(_ENTRY_KEYS - {"executable"}))}')
        entry = dict(entry)
        per_worker = entry.pop('per_worker', False)
        if workers_only and not per_worker:
            continue
        if not entry.get('cmd') and entry['executable'] not in registry:
            skipped.append(entry['executable'])
            continue
        base_ns = entry.pop('namespace', '/') or '/'
        if not base_ns.startswith('/'):
            base_ns = '/' + base_ns
        namespaces = [f"{prefix}{base_ns.rstrip('/')}/worker_{i}" for i in range(workers)] if per_worker \
            else [base_ns]
        for ns in namespaces:
            spec = NodeSpec(namespace=ns, worker=bool(per_worker), **entry)
            if config_path and not spec.cmd and 'config' not in spec.parameters:
                spec.parameters = dict(spec.parameters, config=os.path.abspath(config_path))
            specs.append(spec)
    return specs, skipped


def check_prefix(prefix: str) -> str:
    """Return a worker namespace prefix as ``/a/b`` (no trailing slash; '' for none); CliError if it is not a name."""
    parts = [p for p in (prefix or '').split('/') if p]
    for p in parts:
        if not (p[0].isalpha() or p[0] == '_') or not all(c.isalnum() or c == '_' for c in p):
            raise CliError(f'namespace {prefix!r}: each part must be letters, digits and _, not starting '
                           'with a digit')
    return ''.join(f'/{p}' for p in parts)


def pin_optimizer_to_plan(specs: Sequence[NodeSpec]) -> List[str]:
    """Make the plan's optimizer use only the plan's workers (not others that share the ROS domain)."""
    workers = sorted({spec.namespace for spec in specs if spec.executable in ('worker', 'sim_node')})
    for spec in specs:
        if spec.executable == 'optimizer_node' and 'workers' not in spec.parameters and workers:
            spec.parameters = dict(spec.parameters, workers=workers)
    return workers
