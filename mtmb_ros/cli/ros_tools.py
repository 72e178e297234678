"""The ROS graph tools of ``mtmb``: node, topic, service, param and interface commands, in ros2's formats.

Each ``cmd_*`` function takes the parsed argparse namespace and returns an exit code; it raises
:class:`CliError` for bad input (reported as one line by ``mtmb``). They open their own rclpy context
(:class:`Session`), so they can also be called in-process (tests do). The ROS environment must be set before
this module is imported (``mtmb_ros.ros_env.apply()``; the ``mtmb`` script does it).
"""

import os
import statistics
import sys
import time

from ament_index_python.packages import get_package_share_directory, PackageNotFoundError
from ament_index_python.resources import get_resource, get_resources
import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions
import yaml

from mtmb_ros.cli import msg_yaml
from mtmb_ros.cli.msg_yaml import ConversionError


class CliError(Exception):
    """Bad input or an unavailable graph entity: ``mtmb`` prints ``mtmb: error: <message>`` and exits 1."""


#: How long list commands let discovery run: they stop once the graph is unchanged for SETTLE seconds.
MIN_DISCOVERY = 1.0
SETTLE = 1.0


def full_name(name, namespace):
    """Return the fully qualified node name ('/ns/name')."""
    return namespace.rstrip('/') + '/' + name


def is_hidden(name):
    """Return True for a hidden name (one of its tokens starts with '_'), like ros2's filters."""
    return any(token.startswith('_') for token in name.split('/'))


def absolute(name):
    """Return a topic/service/node name with a leading '/'."""
    return name if name.startswith('/') else '/' + name


class Session:
    """An rclpy context with one hidden node and an executor, closed with the ``with`` block."""

    def __init__(self, name=None):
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

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
        return False

    def close(self):
        """Destroy the node and shut the context down (idempotent)."""
        if self.context.ok():
            self.executor.shutdown()
            self.node.destroy_node()
            self.context.try_shutdown()

    def spin_for(self, seconds):
        """Process callbacks for the given time."""
        end = time.monotonic() + seconds
        while True:
            left = end - time.monotonic()
            if left <= 0:
                return
            self.executor.spin_once(timeout_sec=min(left, 0.05))

    def spin_until(self, predicate, timeout, step=0.05):
        """Process callbacks until predicate() is true (return True) or timeout seconds pass (return False)."""
        end = time.monotonic() + timeout
        while not predicate():
            left = end - time.monotonic()
            if left <= 0:
                return bool(predicate())
            self.executor.spin_once(timeout_sec=min(left, step))
        return True

    def others_discovered(self):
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

    def snapshot(self):
        """Return the whole graph as comparable data (nodes, topics, services)."""
        return (self.node_names(include_hidden=True), self.topics(), self.services())

    def settled(self, fetch, timeout):
        """Return fetch() once discovery has settled, or at timeout.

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
                                          and self.others_discovered()):
                return fetch()
            self.executor.spin_once(timeout_sec=0.05)
            value = self.snapshot()
            if value != last:
                last, since = value, time.monotonic()

    # Graph queries -----------------------------------------------------------------------------------------
    def node_names(self, include_hidden=False):
        """Return the sorted full names of the nodes on the graph."""
        names = {full_name(n, ns) for n, ns in self.node.get_node_names_and_namespaces()}
        if not include_hidden:
            names = {n for n in names if not n.rsplit('/', 1)[-1].startswith('_')}
        return sorted(names)

    def topics(self, include_hidden=True):
        """Return {topic: [types]} of the graph."""
        return {n: list(t) for n, t in self.node.get_topic_names_and_types()
                if include_hidden or not is_hidden(n)}

    def services(self, include_hidden=True):
        """Return {service: [types]} of the graph."""
        return {n: list(t) for n, t in self.node.get_service_names_and_types()
                if include_hidden or not is_hidden(n)}


def _out(args):
    return getattr(args, 'out', None) or sys.stdout


def _print(args, *parts, **kw):
    print(*parts, file=_out(args), flush=True, **kw)


# node ------------------------------------------------------------------------------------------------------
def cmd_node_list(args):
    """mtmb node list [-a] [--spin-time S]."""
    with Session() as s:
        names = s.settled(lambda: s.node_names(args.all), args.spin_time)
    for name in names:
        _print(args, name)
    if args.count_nodes:
        _print(args, len(names))
    return 0


# topic -----------------------------------------------------------------------------------------------------
def _list_names(args, fetch, count):
    """Print the settled graph names from ``fetch`` (name -> types), or only their number."""
    with Session() as s:
        named = s.settled(lambda: fetch(s), args.spin_time)
    if count:
        _print(args, len(named))
        return 0
    for name in sorted(named):
        _print(args, f"{name} [{', '.join(named[name])}]" if args.show_types else name)
    return 0


def cmd_topic_list(args):
    """mtmb topic list [-t] [-c]."""
    return _list_names(args, lambda s: s.topics(args.include_hidden), args.count_topics)


def _wait_topic_type(s, topic, type_name, timeout):
    """Return the message class for topic: type_name if given, else the graph's type (waiting for it)."""
    if type_name:
        return msg_yaml.get_interface(type_name)
    found = {}

    def ready():
        types = s.topics().get(topic)
        if types:
            found['types'] = types
        return bool(types)
    if not s.spin_until(ready, timeout):
        raise CliError(f"topic '{topic}' does not appear to be published yet (waited {timeout:g} s); "
                       'give its type to subscribe anyway')
    if len(found['types']) > 1:
        raise CliError(f"topic '{topic}' has several types ({', '.join(found['types'])}); give one")
    return msg_yaml.get_interface(found['types'][0])


def _qos_for(s, topic, depth=10):
    """Return a QoS that matches the topic's publishers (reliable/transient-local only if they all are)."""
    infos = s.node.get_publishers_info_by_topic(topic)
    reliable = bool(infos) and all(i.qos_profile.reliability == ReliabilityPolicy.RELIABLE for i in infos)
    latched = bool(infos) and all(i.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL for i in infos)
    return QoSProfile(depth=depth,
                      reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE)


def cmd_topic_info(args):
    """mtmb topic info TOPIC."""
    topic = absolute(args.topic)
    with Session() as s:
        s.spin_until(lambda: topic in s.topics(), args.spin_time)
        types = s.topics().get(topic)
        if not types:
            raise CliError(f"unknown topic '{topic}'")
        s.spin_for(SETTLE)
        pubs = s.node.count_publishers(topic)
        subs = s.node.count_subscribers(topic)
    _print(args, f"Type: {'; '.join(types)}")
    _print(args, f'Publisher count: {pubs}')
    _print(args, f'Subscription count: {subs}')
    return 0


def cmd_topic_echo(args):
    """mtmb topic echo TOPIC [TYPE] [--once] [--count N] [--timeout S]."""
    topic = absolute(args.topic)
    limit = 1 if args.once else args.count
    with Session() as s:
        cls = _wait_topic_type(s, topic, args.type, args.timeout or 5.0)
        s.spin_until(lambda: s.node.count_publishers(topic) > 0, 1.0)
        received = []

        def callback(msg):
            received.append(msg)
            _print(args, msg_yaml.msg_to_yaml(msg) + '---')
        s.node.create_subscription(cls, topic, callback, _qos_for(s, topic))
        end = time.monotonic() + args.timeout if args.timeout else None
        while not (limit and len(received) >= limit):
            if end is not None and time.monotonic() >= end:
                if not received:
                    raise CliError(f"no message on '{topic}' within {args.timeout:g} s")
                break
            s.executor.spin_once(timeout_sec=0.1)
    return 0


def hz_report(stamps, window):
    """Return ros2's rate report for the arrival times stamps (last window intervals), or None if < 2."""
    stamps = stamps[-(window + 1):]
    if len(stamps) < 2:
        return None
    deltas = [b - a for a, b in zip(stamps, stamps[1:])]
    mean = sum(deltas) / len(deltas)
    std = statistics.pstdev(deltas)
    return (f'average rate: {1.0 / mean:.3f}\n'
            f'\tmin: {min(deltas):.3f}s max: {max(deltas):.3f}s std dev: {std:.5f}s window: {len(stamps)}')


def cmd_topic_hz(args):
    """mtmb topic hz TOPIC [TYPE] [--window N] [--duration S] [--reports N]."""
    topic = absolute(args.topic)
    with Session() as s:
        cls = _wait_topic_type(s, topic, args.type, args.timeout)
        stamps = []

        def on_message(_msg, info):
            # The middleware's reception time, not the callback's: a busy machine delays the executor and
            # serves queued messages in a burst, which skewed a 1 s window by up to 50%.
            t = info.get('received_timestamp', 0) if isinstance(info, dict) else 0
            stamps.append(t * 1e-9 if t else time.monotonic())
        s.node.create_subscription(cls, topic, on_message, _qos_for(s, topic), raw=True)
        start = time.monotonic()
        next_report = start + 1.0
        reports = 0
        while True:
            now = time.monotonic()
            if args.duration and now - start >= args.duration:
                break
            if args.reports and reports >= args.reports:
                break
            if now >= next_report:
                next_report += 1.0
                text = hz_report(stamps, args.window)
                if text is None:
                    if now - start >= args.timeout:
                        raise CliError(f"fewer than 2 messages on '{topic}' within {args.timeout:g} s")
                    continue
                _print(args, text)
                reports += 1
                del stamps[:-(args.window + 1)]
            s.executor.spin_once(timeout_sec=0.02)
    if reports == 0:
        raise CliError(f"fewer than 2 messages on '{topic}'")
    return 0


def cmd_topic_pub(args):
    """mtmb topic pub TOPIC TYPE [YAML] [--once | --times N] [--rate R] [-w N]."""
    topic = absolute(args.topic)
    cls = msg_yaml.get_interface(args.type)
    if msg_yaml.split_type(args.type)[1] != 'msg':
        raise CliError(f"'{args.type}' is not a message type")
    msg = msg_yaml.yaml_to_msg(cls, args.values)
    times = 1 if args.once else args.times
    wait_subs = args.wait_matching_subscriptions
    if wait_subs is None:
        wait_subs = 1 if times else 0
    with Session() as s:
        pub = s.node.create_publisher(cls, topic, QoSProfile(depth=10))
        if wait_subs:
            s.spin_until(lambda: pub.get_subscription_count() >= wait_subs, args.wait_timeout)
        _print(args, 'publisher: beginning loop')
        count = 0
        period = 1.0 / args.rate if args.rate > 0 else 1.0
        next_time = time.monotonic()
        while not (times and count >= times):
            now = time.monotonic()
            if now < next_time:
                s.executor.spin_once(timeout_sec=min(next_time - now, 0.05))
                continue
            count += 1
            _print(args, f'publishing #{count}: {msg!r}\n')
            pub.publish(msg)
            next_time += period
        pub.wait_for_all_acked()  # reliable delivery of the last message before the process exits
    return 0


# service ---------------------------------------------------------------------------------------------------
def cmd_service_list(args):
    """mtmb service list [-t] [-c]."""
    return _list_names(args, lambda s: s.services(args.include_hidden), args.count_services)


def cmd_service_type(args):
    """mtmb service type SERVICE."""
    service = absolute(args.service)
    with Session() as s:
        if not s.spin_until(lambda: service in s.services(), args.timeout):
            raise CliError(f"unknown service '{service}'")
        for t in s.services()[service]:
            _print(args, t)
    return 0


def call_service(s, service, srv_cls, request, timeout):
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


def cmd_service_call(args):
    """mtmb service call SERVICE TYPE [YAML] [--timeout S]."""
    service = absolute(args.service)
    if msg_yaml.split_type(args.type)[1] != 'srv':
        raise CliError(f"'{args.type}' is not a service type (expected pkg/srv/Name)")
    srv_cls = msg_yaml.get_interface(args.type)
    request = msg_yaml.yaml_to_msg(srv_cls.Request, args.values)
    with Session() as s:
        _print(args, 'waiting for service to become available...')
        response = call_service(s, service, srv_cls, request, args.timeout)
    _print(args, f'requester: making request: {request!r}\n')
    _print(args, 'response:')
    _print(args, f'{response!r}\n')
    return 0


# param -----------------------------------------------------------------------------------------------------
def _param_service(s, node_name, kind, timeout):
    from rcl_interfaces import srv
    cls = {'list': srv.ListParameters, 'get': srv.GetParameters, 'set': srv.SetParameters}[kind]
    name = f"{absolute(node_name).rstrip('/')}/{kind}_parameters"
    if not s.spin_until(lambda: name in s.services(), timeout):
        raise CliError(f"node '{absolute(node_name)}' not found (no service {name} within {timeout:g} s)")
    return name, cls


def _list_params(s, node_name, timeout):
    name, cls = _param_service(s, node_name, 'list', timeout)
    return sorted(call_service(s, name, cls, cls.Request(), timeout).result.names)


def cmd_param_list(args):
    """mtmb param list [NODE]."""
    with Session() as s:
        if args.node:
            for p in _list_params(s, args.node, args.timeout):
                _print(args, f'  {p}')
            return 0
        for node in s.settled(s.node_names, args.timeout):
            try:
                params = _list_params(s, node, 1.0)
            except CliError:
                continue  # a node without parameter services
            _print(args, f'{node}:')
            for p in params:
                _print(args, f'  {p}')
    return 0


_TYPE_LABELS = {1: ('Boolean', False), 2: ('Integer', False), 3: ('Double', False), 4: ('String', False),
                5: ('Byte', True), 6: ('Boolean', True), 7: ('Integer', True), 8: ('Double', True),
                9: ('String', True)}


def format_parameter_value(value):
    """Return ros2's text for an rcl_interfaces/ParameterValue ('Integer value is: 3', ...)."""
    from rclpy.parameter import parameter_value_to_python
    if value.type == 0:
        return 'Parameter not set.'
    label, is_array = _TYPE_LABELS[value.type]
    py = parameter_value_to_python(value)
    if is_array:
        return f'{label} values are: {list(py)}'
    return f'{label} value is: {py}'


def cmd_param_get(args):
    """mtmb param get NODE NAME."""
    with Session() as s:
        name, cls = _param_service(s, args.node, 'get', args.timeout)
        response = call_service(s, name, cls, cls.Request(names=[args.name]), args.timeout)
    if not response.values or response.values[0].type == 0:
        raise CliError(f"parameter '{args.name}' is not set on '{absolute(args.node)}'")
    _print(args, format_parameter_value(response.values[0]))
    return 0


def parameter_value_from_text(text):
    """Return an rcl_interfaces/ParameterValue from YAML text ('3', '1.5', 'true', '[1, 2]', 'hello')."""
    from rcl_interfaces.msg import ParameterType, ParameterValue
    try:
        value = yaml.safe_load(text)
    except yaml.YAMLError:
        value = text
    pv = ParameterValue()
    if isinstance(value, bool):
        pv.type, pv.bool_value = ParameterType.PARAMETER_BOOL, value
    elif isinstance(value, int):
        pv.type, pv.integer_value = ParameterType.PARAMETER_INTEGER, value
    elif isinstance(value, float):
        pv.type, pv.double_value = ParameterType.PARAMETER_DOUBLE, value
    elif isinstance(value, list) and value and all(isinstance(v, bool) for v in value):
        pv.type, pv.bool_array_value = ParameterType.PARAMETER_BOOL_ARRAY, value
    elif isinstance(value, list) and value and all(isinstance(v, int) and not isinstance(v, bool) for v in value):
        pv.type, pv.integer_array_value = ParameterType.PARAMETER_INTEGER_ARRAY, value
    elif isinstance(value, list) and value and all(isinstance(v, (int, float)) and not isinstance(v, bool)
                                                   for v in value):
        pv.type, pv.double_array_value = ParameterType.PARAMETER_DOUBLE_ARRAY, [float(v) for v in value]
    elif isinstance(value, list) and value and all(isinstance(v, str) for v in value):
        pv.type, pv.string_array_value = ParameterType.PARAMETER_STRING_ARRAY, value
    elif isinstance(value, (list, dict)):
        raise CliError(f"cannot set a parameter to {text!r} (lists must be non-empty and of one type)")
    else:
        pv.type, pv.string_value = ParameterType.PARAMETER_STRING, text if value is None else str(value)
    return pv


def cmd_param_set(args):
    """mtmb param set NODE NAME VALUE."""
    from rcl_interfaces.msg import Parameter
    value = parameter_value_from_text(args.value)
    with Session() as s:
        name, cls = _param_service(s, args.node, 'set', args.timeout)
        request = cls.Request(parameters=[Parameter(name=args.name, value=value)])
        result = call_service(s, name, cls, request, args.timeout).results[0]
    if not result.successful:
        raise CliError(f'Setting parameter failed: {result.reason}' if result.reason else
                       'Setting parameter failed')
    _print(args, 'Set parameter successful')
    return 0


# interface -------------------------------------------------------------------------------------------------
_PRIMITIVES = {'bool', 'byte', 'char', 'float32', 'float64', 'int8', 'uint8', 'int16', 'uint16', 'int32',
               'uint32', 'int64', 'uint64', 'string', 'wstring'}


def package_interfaces(package):
    """Return the sorted 'pkg/msg/Name' types of one installed interface package."""
    try:
        content, _prefix = get_resource('rosidl_interfaces', package)
    except LookupError:
        raise CliError(f"unknown interface package '{package}'") from None
    names = set()
    for line in content.splitlines():
        stem, ext = os.path.splitext(line.strip())
        if ext in ('.msg', '.srv', '.action', '.idl') and '/' in stem:
            names.add(f'{package}/{stem}')
    return sorted(names)


def all_interfaces():
    """Return {'msg': [...], 'srv': [...], 'action': [...]} of every installed interface package."""
    found = {'msg': [], 'srv': [], 'action': []}
    for package in sorted(get_resources('rosidl_interfaces')):
        for t in package_interfaces(package):
            kind = t.split('/')[1]
            if kind in found:
                found[kind].append(t)
    return found


def cmd_interface_list(args):
    """mtmb interface list [-m] [-s] [-a]."""
    found = all_interfaces()
    wanted = [k for k, flag in (('msg', args.only_msgs), ('srv', args.only_srvs), ('action', args.only_actions))
              if flag] or ['msg', 'srv', 'action']
    titles = {'msg': 'Messages:', 'srv': 'Services:', 'action': 'Actions:'}
    for kind in wanted:
        _print(args, titles[kind])
        for t in found[kind]:
            _print(args, f'    {t}')
    return 0


def cmd_interface_package(args):
    """mtmb interface package PKG."""
    for t in package_interfaces(args.package):
        _print(args, t)
    return 0


def interface_file(type_name):
    """Return the path of the installed .msg/.srv/.action file of 'pkg/kind/Name'."""
    pkg, kind, name = msg_yaml.split_type(type_name)
    try:
        share = get_package_share_directory(pkg)
    except PackageNotFoundError:
        raise CliError(f"unknown interface package '{pkg}'") from None
    path = os.path.join(share, kind, f'{name}.{kind}')
    if not os.path.isfile(path):
        raise CliError(f"unknown interface '{pkg}/{kind}/{name}'")
    return path


def _nested_type(field_type, package):
    base = field_type.split('[')[0].split('<=')[0]
    if base in _PRIMITIVES:
        return None
    if '/' in base:
        pkg, name = base.split('/', 1)
        return f'{pkg}/msg/{name.split("/")[-1]}'
    return f'{package}/msg/{base}'


def show_lines(type_name, indent='', expand=True):
    """Return the definition lines of type_name; nested types are expanded below their field (ros2 style)."""
    pkg = msg_yaml.split_type(type_name)[0]
    with open(interface_file(type_name), encoding='utf-8') as f:
        text = f.read()
    lines = []
    for raw in text.splitlines():
        line = raw.rstrip()
        code = line.split('#', 1)[0].strip()
        if indent:  # nested definitions: fields and constants only, like ros2
            if not code:
                continue
            line = code
        lines.append(indent + line)
        parts = code.split()
        if expand and len(parts) >= 2 and '=' not in code and code != '---':
            nested = _nested_type(parts[0], pkg)
            if nested:
                lines.extend(show_lines(nested, indent + '\t'))
    return lines


def cmd_interface_show(args):
    """mtmb interface show TYPE."""
    for line in show_lines(args.type, expand=not args.raw):
        _print(args, line)
    return 0


def is_cli_error(exc):
    """Return True for the exceptions ``mtmb`` reports as one error line."""
    return isinstance(exc, (CliError, ConversionError))
