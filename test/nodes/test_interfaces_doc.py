"""doc/interfaces.md is what the nodes give: regenerated from them, and compared with the live graph."""

import importlib.util
import os
import time

import pytest
from ros_session import start_node_process, stop_process_group, TEST_DOMAIN, wait_for_node

pytestmark = pytest.mark.ros
ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def tool():
    """Return the module tools/interfaces_doc.py."""
    spec = importlib.util.spec_from_file_location('interfaces_doc', os.path.join(ROOT, 'tools', 'interfaces_doc.py'))
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


DOC = tool()
PAGE = open(DOC.PAGE).read()


def test_the_page_is_what_the_nodes_give():
    # Every column, the QoS depth included (discovery does not carry it): run tools/interfaces_doc.py to update.
    assert DOC.render(DOC.read_nodes(TEST_DOMAIN)) == PAGE


#: (node, namespace) of the processes below: a composed worker, the two worker nodes apart, the others.
LIVE = [('sim_node', '/worker_0'), ('wbc_node', '/worker_0'), ('sim_node', '/worker_1'), ('wbc_node', '/worker_1'),
        ('optimizer_node', '/'), ('reflex_node', '/')]
WORKERS = ('/worker_0', '/worker_1')


@pytest.fixture(scope='module')
def graph():
    procs = [start_node_process('mtmb_ros.nodes.worker', '/worker_0'),
             start_node_process('mtmb_ros.nodes.sim_node', '/worker_1'),
             start_node_process('mtmb_ros.nodes.wbc_node', '/worker_1'),
             start_node_process('mtmb_ros.nodes.optimizer_node', '/'),
             start_node_process('mtmb_ros.nodes.reflex_node', '/')]
    try:
        for (name, ns), proc in zip(LIVE, [procs[0], procs[0]] + procs[1:]):
            wait_for_node(f"{ns.rstrip('/')}/{name}", timeout=120.0, proc=proc)
        yield procs
    finally:
        for p in procs:
            stop_process_group(p)


def resolve(name, ns):
    return name if name.startswith('/') else f"{ns.rstrip('/')}/{name}"


def expected_endpoints(node, ns, workers=WORKERS):
    """Return the page's topics and services of ``node`` in ``ns``, resolved (QoS without the depth)."""
    section = DOC.parse_page(PAGE)[node]
    topics = set()
    for direction, name, type_name, reliability, durability, _depth in section["topics"]:
        names = [name.replace('<worker>', w) for w in workers] if '<worker>' in name else [name]
        topics |= {(direction, resolve(n, ns), type_name, reliability, durability) for n in names}
    return topics, {(resolve(n, ns), t) for n, t in section['services']}


def live_endpoints(s, node, ns):
    """Return the live graph's topics (with the QoS of this node's endpoint) and services of ``node``."""
    topics = set()
    g = s.node
    for direction, by_node, info in (('publishes', g.get_publisher_names_and_types_by_node,
                                      g.get_publishers_info_by_topic),
                                     ('subscribes', g.get_subscriber_names_and_types_by_node,
                                      g.get_subscriptions_info_by_topic)):
        for topic, types in by_node(node, ns):
            if topic in DOC.RCL_TOPICS:
                continue
            mine = [i.qos_profile for i in info(topic) if (i.node_name, i.node_namespace) == (node, ns)]
            for t in types:
                for q in mine:
                    topics.add((direction, topic, t) + DOC.qos_text(q)[:2])
    services = {(n, t) for n, types in g.get_service_names_and_types_by_node(node, ns) for t in types
                if not t.startswith(DOC.RCL_SERVICE_PACKAGES)}
    return topics, services


def test_the_live_graph_is_the_page(graph):
    from rclpy._rclpy_pybind11 import NodeNameNonExistentError

    from mtmb_ros.cli.ros_tools import Session
    with Session() as s:
        diffs = {}
        end = time.monotonic() + 120     # discovery (and the optimizer finding both workers) on a loaded machine
        while True:
            diffs = {}
            for node, ns in LIVE:
                try:
                    got = live_endpoints(s, node, ns)
                except NodeNameNonExistentError:      # not discovered by this session yet
                    got = (set(), set())
                # the optimizer takes every worker on the domain (a module before this one may leave some)
                workers = sorted({n[:-len('/run_episode')] for n, _ in s.node.get_service_names_and_types()
                                  if n.endswith('/run_episode')} | set(WORKERS))
                want = expected_endpoints(node, ns, workers)
                for kind, w, g in zip(('topics', 'services'), want, got):
                    if w != g:
                        diffs[(node, ns, kind)] = {'page only': sorted(w - g), 'live only': sorted(g - w)}
            if not diffs or time.monotonic() > end:
                break
            s.spin_for(0.5)
    assert not diffs, diffs


def test_the_live_parameters_are_the_page(graph):
    from rcl_interfaces.srv import DescribeParameters, GetParameters

    from mtmb_ros.cli.param import list_params, param_service
    from mtmb_ros.cli.ros_tools import call_service, Session
    sections = DOC.parse_page(PAGE)
    with Session() as s:
        for node, ns in LIVE:
            full = f"{ns.rstrip('/')}/{node}"
            names = list_params(s, full, 60.0)
            assert sorted(sections[node]['parameters']) == names, (full, names)
            srv, cls = param_service(s, full, 'describe', 60.0)
            described = call_service(s, srv, DescribeParameters, cls.Request(names=names), 60.0).descriptors
            srv, cls = param_service(s, full, 'get', 60.0)
            values = call_service(s, srv, GetParameters, cls.Request(names=names), 60.0).values
            for name, d, v in zip(names, described, values):
                kind = 'dynamic' if d.dynamic_typing else DOC.TYPE_NAMES[d.type]
                value = DOC.value_text(_value(v))
                assert (kind, value) == sections[node]['parameters'][name], (full, name)


def _value(v):
    """Return the Python value of an rcl_interfaces ParameterValue."""
    from rclpy.parameter import parameter_value_to_python
    return parameter_value_to_python(v)
