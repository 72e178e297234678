"""Write doc/interfaces.md: every node's topics, services and parameters, read from the nodes themselves.

    .venv/bin/python tools/interfaces_doc.py             # rewrite doc/interfaces.md
    .venv/bin/python tools/interfaces_doc.py --check     # exit 1 if the page is not what the nodes give

The nodes (``NODES``) are constructed in this process under config/default.yaml, on a ROS domain of their
own with localhost discovery, and read back: their publishers and subscriptions with their QoS (reliability,
durability, depth), their services, and their declared parameters with the type, the value at start-up and the
descriptor. What a parameter does and its range come from ``NODE_PARAMETERS`` (the checks in the node modules)
and, for ``wbc_node``'s read-only mirrors of the ``controller`` section, from config/default.yaml's comments.
``test/nodes/test_interfaces_doc.py`` starts the real node processes and fails when the page and the live graph
differ, or when this script would write another page.
"""

import argparse
import importlib
import os
import re
import sys
from typing import Any, Dict, List, Optional, Tuple

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
PAGE = os.path.join(ROOT, 'doc', 'interfaces.md')

#: (node name, module, class, namespace it runs in): the nodes of ``mtmb up``, and the reflex node.
NODES = [
    ('sim_node', 'mtmb_ros.nodes.sim_node', 'SimNode', '/worker_0'),
    ('wbc_node', 'mtmb_ros.nodes.wbc_node', 'WbcNode', '/worker_0'),
    ('optimizer_node', 'mtmb_ros.nodes.optimizer_node', 'OptimizerNode', '/'),
    ('reflex_node', 'mtmb_ros.nodes.reflex_node', 'ReflexNode', '/'),
]

#: rclpy's own endpoints of every node, left out of the tables (the intro names them).
RCL_TOPICS = ('/rosout', '/parameter_events')
RCL_SERVICE_PACKAGES = ('rcl_interfaces/srv/', 'type_description_interfaces/srv/')

#: Endpoints a node makes at run time, per worker it discovers: (node, direction, name, type, QoS of).
DYNAMIC = [('optimizer_node', 'subscribes', '<worker>/episode_result', 'mtmb_interfaces/msg/EpisodeResult',
            'mtmb_ros.nodes.sim_node:LOCKSTEP_QOS')]

#: What each node-level parameter does and its range, as the node checks it.
NODE_PARAMETERS: Dict[str, Dict[str, Tuple[str, str]]] = {
    '*': {'use_sim_time': ("rclpy's: take the time from `/clock`", 'true / false'),
          'start_type_description_service': ("rclpy's: serve the node's type descriptions", 'true / false')},
    'sim_node': {
        'config': ('YAML configuration file, merged over config/default.yaml (empty: the defaults); '
                   'the controller node must read the same', 'a file'),
        'step_timeout': ('s a controller may stay silent before the episode ends with `worker_timeout`',
                         '(0, 3600]'),
        'ready_timeout': ("s to wait for the controller's ready answer to `episode_start`", '(0, 3600]'),
        'monitor_every': ('control periods between `clock` / `joint_states` samples (0: never)', '>= 0'),
        'viewer_rate': ('Hz of simulated time of the `markers` frames (0: off)', '[0, 10000], int or double'),
    },
    'wbc_node': {
        'config': ('YAML configuration file (empty: the defaults); the sim node must read the same', 'a file'),
        'lookahead': ('control periods answered per `sim_step` in open loop (0: 16 across processes, '
                      '1 in a composed worker)', '>= 0'),
    },
    'optimizer_node': {
        'config': ('YAML configuration file (empty: the defaults): the experiments\' defaults', 'a file'),
        'workers': ("worker namespaces to use (`['']`: every namespace with a `run_episode` service)",
                    'names'),
        'progress_period': ('s between `experiment_progress` messages', '> 0'),
        'results_root': ("folder of new results folders (empty: the config's `experiment.results_root`)",
                         'a folder'),
        'allow_results_outside_root': ('accept a `results_dir` outside the results root', 'true / false'),
        'resume_interrupted': ('at start-up, resume an experiment this node was running when it was killed',
                               'true / false'),
    },
    'reflex_node': {
        'model': ('the reflex model file (default: the published one); a file that cannot be used is refused '
                  'and the model in use kept', 'a model file'),
    },
}

#: What the ``controller`` keys without a comment in config/default.yaml do (the rest: ``<task>_weight`` and
#: ``<task>_kp`` are a QP task's weight and gain).
CONTROLLER_WORDS = {
    'dv_reg': 'weight of the joint accelerations in the QP cost (regularisation)',
    'force_reg': 'weight of the contact forces in the QP cost (regularisation)',
    'foot_fmax': 'N, largest normal force of a foot',
    'hand_fmax': 'N, largest normal force of a hand in contact',
    'hand_mu': 'hand friction coefficient in the QP',
}

TYPE_NAMES = {1: 'bool', 2: 'integer', 3: 'double', 4: 'string', 5: 'byte[]', 6: 'bool[]', 7: 'integer[]',
              8: 'double[]', 9: 'string[]'}


def controller_comments(path: Optional[str] = None) -> Dict[str, str]:
    """Return the comment of each key of config/default.yaml's ``controller`` section (continuations joined)."""
    comments: Dict[str, str] = {}
    key, inside = None, False
    for line in open(path or os.path.join(ROOT, 'config', 'default.yaml')):
        if re.match(r'^\S', line):
            inside, key = line.startswith('controller:'), None
            continue
        if not inside:
            continue
        m = re.match(r'^  (\w+):[^#]*(?:#\s?(.*))?$', line.rstrip('\n'))
        if m:
            key = m.group(1)
            comments[key] = (m.group(2) or '').strip()
            continue
        m = re.match(r'^\s+#\s?(.*)$', line.rstrip('\n'))
        if m and key:
            comments[key] = f'{comments[key]} {m.group(1).strip()}'.strip()
    return comments


def qos_text(qos: Any) -> Tuple[str, str, str]:
    """Return (reliability, durability, depth) of a QoS profile, as the page prints them."""
    from rclpy.qos import HistoryPolicy
    depth = 'all' if qos.history == HistoryPolicy.KEEP_ALL else str(qos.depth)
    return qos.reliability.name.lower(), qos.durability.name.lower(), depth


def qos_of(ref: str) -> Any:
    """Return the QoS profile named ``module:NAME``."""
    module, name = ref.split(':')
    return getattr(importlib.import_module(module), name)


def value_text(value: Any) -> str:
    """Return a parameter value as YAML prints it; paths inside the repository relative to it."""
    if isinstance(value, bool):
        return 'true' if value else 'false'
    if isinstance(value, str):
        if value.startswith(ROOT + os.sep):
            value = os.path.relpath(value, ROOT)
        return repr(value)
    if isinstance(value, (list, tuple)) or type(value).__name__ == 'array':
        return '[' + ', '.join(value_text(v) for v in value) + ']'
    return repr(value)


def relative(name: str, namespace: str) -> str:
    """Return a resolved name relative to the node's namespace (absolute when outside it)."""
    prefix = namespace.rstrip('/') + '/'
    return name[len(prefix):] if name.startswith(prefix) else name


def read_node(node: Any) -> Dict[str, Any]:
    """Return the topics, services and parameters of a constructed node."""
    from mtmb_ros.msg_yaml import type_name_of
    ns = node.get_namespace()
    topics = []
    for direction, endpoints in (('publishes', node.publishers), ('subscribes', node.subscriptions)):
        for e in endpoints:
            if e.topic_name in RCL_TOPICS:
                continue
            topics.append((direction, relative(e.topic_name, ns), type_name_of(e.msg_type)) + qos_text(e.qos_profile))
    services = sorted((relative(s.service_name, ns), type_name_of(s.srv_type)) for s in node.services
                      if not type_name_of(s.srv_type).startswith(RCL_SERVICE_PACKAGES))
    params = []
    for name in sorted(node._parameters):
        d = node.describe_parameter(name)
        kind = 'dynamic' if d.dynamic_typing else TYPE_NAMES.get(d.type, str(d.type))
        params.append((name, kind, value_text(node.get_parameter(name).value), d.read_only))
    return {'namespace': ns, 'topics': sorted(topics, key=lambda t: (t[0] != 'publishes', t[1])),
            'services': services, 'parameters': params}


def read_nodes(domain: int) -> Dict[str, Dict[str, Any]]:
    """Construct every node of ``NODES`` in this process on ROS domain ``domain``; return what each has."""
    import rclpy
    ctx = rclpy.Context()
    rclpy.init(context=ctx, args=[], domain_id=domain)
    out = {}
    try:
        for name, module, cls, ns in NODES:
            node = getattr(importlib.import_module(module), cls)(context=ctx, namespace=ns)
            try:
                out[name] = read_node(node)
            finally:
                node.destroy_node()
    finally:
        rclpy.try_shutdown(context=ctx)
    for node, direction, topic, type_name, ref in DYNAMIC:
        out[node]['topics'].append((direction, topic, type_name) + qos_text(qos_of(ref)))
    return out


def parameter_row(node: str, name: str, kind: str, value: str, read_only: bool,
                  comments: Dict[str, str]) -> str:
    """Return the table row of one parameter; a parameter without a description is an error."""
    known = dict(NODE_PARAMETERS['*'], **NODE_PARAMETERS.get(node, {}))
    mirror = node == 'wbc_node' and name not in known and name in comments
    if name in known:
        what, limits = known[name]
    elif mirror:        # refused by the node's set-parameters callback: set it in the config file
        task = re.match(r'^(\w+?)_(weight|kp)$', name)
        what = comments[name] or CONTROLLER_WORDS.get(name) or (
            task and f"{'weight' if task.group(2) == 'weight' else 'gain'} of the {task.group(1)} task in the QP")
        if not what:
            raise KeyError(f'controller.{name}: no comment in config/default.yaml and none in CONTROLLER_WORDS')
        limits = f'`controller.{name}`'
    else:
        raise KeyError(f'{node}.{name}: no description (add it to NODE_PARAMETERS in tools/interfaces_doc.py)')
    flag = ', read-only' if read_only or mirror else ''
    return f'| `{name}` | {kind}{flag} | `{value}` | {limits} | {what} |'


HEADER = """# Interfaces of the nodes

Generated by `tools/interfaces_doc.py` from the nodes themselves under `config/default.yaml` (each node
constructed and read back: its publishers, subscriptions, services and declared parameters) and from
`config/default.yaml`'s comments; do not edit it by hand. `test/nodes/test_interfaces_doc.py` starts the real
node processes (a composed `worker`, `sim_node` and `wbc_node` as two processes, `optimizer_node`,
`reflex_node`) on a ROS domain of its own and fails when this page and the live graph differ.

Names are relative to the node's namespace (`/worker_<i>` for the worker nodes, `/` for the others). QoS is
reliability, durability and history depth (keep last). Every node also has rclpy's `/rosout` and
`/parameter_events` and its parameter services (`rcl_interfaces/srv/*`, `type_description_interfaces`), not
listed. The message and service definitions are in `msg_defs/` (`mtmb interface show TYPE`).

A composed **`worker`** (`mtmb run worker`, the default of `mtmb up`) is `sim_node` and `wbc_node` in one
process, with the same topics, services and parameters as below: the lockstep messages (`episode_start`,
`sim_step`, `controller_command`) between its two nodes are handed over in-process, and go out over DDS too
only when another subscriber is matched ([architecture.md](architecture.md#nodes-and-lockstep)).

`wbc_node`'s parameters other than `config` and `lookahead` mirror the `controller` section of its
configuration, read-only: their range is that key's in `mtmb_ros/config.py` (an out-of-range value in the file
is an error naming the key), and they change with the file, not with `mtmb param set`.
"""


def render(nodes: Dict[str, Dict[str, Any]]) -> str:
    """Return the page for what :func:`read_nodes` found."""
    comments = controller_comments()
    parts = [HEADER]
    for name, module, _cls, _ns in NODES:
        n = nodes[name]
        doc = (importlib.import_module(module).__doc__ or '').strip().splitlines()[0].replace('``', '`')
        parts.append(f'## {name}\n\n`{module}`, in `{n["namespace"]}`: {doc}\n')
        if n['topics']:
            parts.append('| topic | direction | type | reliability | durability | depth |\n'
                         '| --- | --- | --- | --- | --- | --- |')
            parts += [f'| `{t}` | {d} | `{ty}` | {r} | {du} | {de} |' for d, t, ty, r, du, de in n['topics']]
        else:
            parts.append('No topics of its own.')
        parts.append('')
        if n['services']:
            parts.append('| service | type |\n| --- | --- |')
            parts += [f'| `{s}` | `{ty}` |' for s, ty in n['services']]
            parts.append('')
        parts.append('| parameter | type | default | range | what it does |\n| --- | --- | --- | --- | --- |')
        parts += [parameter_row(name, *p, comments=comments) for p in n['parameters']]
        parts.append('')
    return '\n'.join(parts)


def parse_page(text: str) -> Dict[str, Dict[str, Any]]:
    """Return, per node section of a page, its topics, services and parameters (name -> type) as printed."""
    out: Dict[str, Dict[str, Any]] = {}
    node: Optional[str] = None
    for line in text.splitlines():
        m = re.match(r'^## (\w+)$', line)
        if m:
            node = m.group(1)
            out[node] = {'topics': [], 'services': [], 'parameters': {}}
            continue
        cells = [c.strip().strip('`') for c in line.strip().strip('|').split('|')] if line.startswith('| `') else []
        if node is None or not cells:
            continue
        if len(cells) == 6:
            out[node]['topics'].append((cells[1], cells[0], cells[2], cells[3], cells[4], cells[5]))
        elif len(cells) == 2:
            out[node]['services'].append((cells[0], cells[1]))
        elif len(cells) == 5:
            out[node]['parameters'][cells[0]] = (cells[1].replace(', read-only', ''), cells[2])
    return out


def main(argv: Optional[List[str]] = None) -> int:
    """Write (or with --check, compare) doc/interfaces.md."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument('--check', action='store_true', help='exit 1 if the page differs from what the nodes give')
    p.add_argument('--out', default=PAGE)
    args = p.parse_args(argv)
    sys.path.insert(0, ROOT)
    from mtmb_ros import ros_env
    try:
        import domain_coordinator
    except ImportError:
        domain_coordinator = None
    if domain_coordinator is None:
        domain = ros_env.test_domain_id()
        ros_env.apply(domain_id=domain, force_domain=True)
        text = render(read_nodes(domain))
    else:       # a domain no test session or other launch holds
        with domain_coordinator.domain_id(selector=ros_env.test_domain_ids()) as domain:
            ros_env.apply(domain_id=domain, force_domain=True)
            text = render(read_nodes(domain))
    if args.check:
        same = os.path.exists(args.out) and open(args.out).read() == text
        print(f'{args.out}: ' + ('up to date' if same else 'differs from the nodes: run tools/interfaces_doc.py'))
        return 0 if same else 1
    with open(args.out, 'w') as f:
        f.write(text)
    print(f'wrote {args.out}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
