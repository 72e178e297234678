"""``mtmb param list|get|set``: node parameters through their parameter services, in ``ros2 param``'s formats.

``set`` reads the parameter's declared type first (``describe_parameters``) and converts the YAML value to it
where no information is lost: an integer for a double parameter (``5`` -> 5.0), integers for a double array,
any scalar text for a string parameter. A value of another kind is refused with a message naming the
parameter and its type; undeclared and dynamically typed parameters get the value as YAML reads it.
"""

import argparse
from typing import Any, List, Tuple

import yaml

from mtmb_ros.cli.ros_tools import absolute, call_service, CliError, emit, Session


def add_parser(sub: Any) -> None:
    """Add the ``param`` command and its verbs to the ``mtmb`` parser."""
    verbs = sub.add_parser('param', help='node parameters').add_subparsers(dest='verb', required=True)
    p = verbs.add_parser('list', help='list parameters of one node or all')
    p.add_argument('node', nargs='?')
    p.add_argument('--timeout', type=float, default=5.0)
    p = verbs.add_parser('get', help='get a parameter')
    p.add_argument('node')
    p.add_argument('name')
    p.add_argument('--timeout', type=float, default=5.0)
    p = verbs.add_parser('set', help='set a parameter (value as YAML: 3, 1.5, true, [1, 2], text)')
    p.add_argument('node')
    p.add_argument('name')
    p.add_argument('value')
    p.add_argument('--timeout', type=float, default=5.0)


def param_service(s: Session, node_name: str, kind: str, timeout: float) -> Tuple[str, Any]:
    """Return (name, type) of a node's ``<kind>_parameters`` service, once it is on the graph."""
    from rcl_interfaces import srv
    cls = {'list': srv.ListParameters, 'get': srv.GetParameters, 'set': srv.SetParameters,
           'describe': srv.DescribeParameters}[kind]
    name = f"{absolute(node_name).rstrip('/')}/{kind}_parameters"
    if not s.spin_until(lambda: name in s.services(), timeout):
        raise CliError(f"node '{absolute(node_name)}' not found (no service {name} within {timeout:g} s)")
    return name, cls


def list_params(s: Session, node_name: str, timeout: float) -> List[str]:
    """Return the sorted parameter names of a node."""
    name, cls = param_service(s, node_name, 'list', timeout)
    return sorted(call_service(s, name, cls, cls.Request(), timeout).result.names)


_TYPE_LABELS = {1: ('Boolean', False), 2: ('Integer', False), 3: ('Double', False), 4: ('String', False),
                5: ('Byte', True), 6: ('Boolean', True), 7: ('Integer', True), 8: ('Double', True),
                9: ('String', True)}

#: How a refusal names each parameter type.
TYPE_NAMES = {1: 'a boolean', 2: 'an integer', 3: 'a double', 4: 'a string', 5: 'a byte array',
              6: 'a boolean array', 7: 'an integer array', 8: 'a double array', 9: 'a string array'}


def format_parameter_value(value: Any) -> str:
    """Return ros2's text for an rcl_interfaces/ParameterValue ('Integer value is: 3', ...)."""
    from rclpy.parameter import parameter_value_to_python
    if value.type == 0:
        return 'Parameter not set.'
    label, is_array = _TYPE_LABELS[value.type]
    py = parameter_value_to_python(value)
    if is_array:
        return f'{label} values are: {list(py)}'
    return f'{label} value is: {py}'


def _is_int(v: Any) -> bool:
    return isinstance(v, int) and not isinstance(v, bool)


def _is_number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def parameter_value_from_text(text: str, expected: int = 0, name: str = '') -> Any:
    """Return an rcl_interfaces/ParameterValue from YAML text ('3', '1.5', 'true', '[1, 2]', 'hello').

    ``expected`` is the parameter's declared ParameterType (0, not set: the type YAML reads); an integer
    becomes a double for a double parameter, and any scalar its text for a string parameter. A value that
    cannot be given that type raises :class:`CliError` naming the parameter ``name`` and the type.
    """
    from rcl_interfaces.msg import ParameterType as T, ParameterValue
    try:
        value = yaml.safe_load(text)
    except yaml.YAMLError:
        value = text
    scalar = not isinstance(value, (list, dict))
    if expected == T.PARAMETER_DOUBLE and _is_int(value):
        value = float(value)
    elif expected == T.PARAMETER_DOUBLE_ARRAY and isinstance(value, list) and all(map(_is_number, value)):
        value = [float(v) for v in value]
    elif expected == T.PARAMETER_STRING and scalar:
        value = text
    elif expected == T.PARAMETER_STRING_ARRAY and isinstance(value, list) and value and \
            not any(isinstance(v, (list, dict)) for v in value):
        value = ['' if v is None else str(v) for v in value]
    pv = ParameterValue()
    if isinstance(value, bool):
        pv.type, pv.bool_value = T.PARAMETER_BOOL, value
    elif isinstance(value, int):
        pv.type, pv.integer_value = T.PARAMETER_INTEGER, value
    elif isinstance(value, float):
        pv.type, pv.double_value = T.PARAMETER_DOUBLE, value
    elif isinstance(value, list) and value and all(isinstance(v, bool) for v in value):
        pv.type, pv.bool_array_value = T.PARAMETER_BOOL_ARRAY, value
    elif isinstance(value, list) and value and all(map(_is_int, value)):
        pv.type, pv.integer_array_value = T.PARAMETER_INTEGER_ARRAY, value
    elif isinstance(value, list) and value and all(map(_is_number, value)):
        pv.type, pv.double_array_value = T.PARAMETER_DOUBLE_ARRAY, [float(v) for v in value]
    elif isinstance(value, list) and value and all(isinstance(v, str) for v in value):
        pv.type, pv.string_array_value = T.PARAMETER_STRING_ARRAY, value
    elif isinstance(value, (list, dict)):
        raise CliError(f"cannot set a parameter to {text!r} (lists must be non-empty and of one type)")
    else:
        pv.type, pv.string_value = T.PARAMETER_STRING, text if value is None else str(value)
    if expected in TYPE_NAMES and pv.type != expected:
        raise CliError(f"parameter '{name}' is {TYPE_NAMES[expected]}: {text!r} is {TYPE_NAMES[pv.type]}")
    return pv


def declared_type(s: Session, node_name: str, name: str, timeout: float) -> Tuple[int, bool]:
    """Return (ParameterType, dynamic typing) of a node's parameter; (0, False) if it is not declared."""
    service, cls = param_service(s, node_name, 'describe', timeout)
    descriptors = call_service(s, service, cls, cls.Request(names=[name]), timeout).descriptors
    if not descriptors:
        return 0, False
    return int(descriptors[0].type), bool(descriptors[0].dynamic_typing)


def cmd_list(args: argparse.Namespace) -> int:
    """mtmb param list [NODE]."""
    with Session() as s:
        if args.node:
            for p in list_params(s, args.node, args.timeout):
                emit(args, f'  {p}')
            return 0
        for node in s.settled(s.node_names, args.timeout):
            try:
                params = list_params(s, node, 1.0)
            except CliError:
                continue  # a node without parameter services
            emit(args, f'{node}:')
            for p in params:
                emit(args, f'  {p}')
    return 0


def cmd_get(args: argparse.Namespace) -> int:
    """mtmb param get NODE NAME."""
    with Session() as s:
        name, cls = param_service(s, args.node, 'get', args.timeout)
        response = call_service(s, name, cls, cls.Request(names=[args.name]), args.timeout)
    if not response.values or response.values[0].type == 0:
        raise CliError(f"parameter '{args.name}' is not set on '{absolute(args.node)}'")
    emit(args, format_parameter_value(response.values[0]))
    return 0


def cmd_set(args: argparse.Namespace) -> int:
    """mtmb param set NODE NAME VALUE."""
    from rcl_interfaces.msg import Parameter
    with Session() as s:
        expected, dynamic = declared_type(s, args.node, args.name, args.timeout)
        value = parameter_value_from_text(args.value, 0 if dynamic else expected, args.name)
        name, cls = param_service(s, args.node, 'set', args.timeout)
        request = cls.Request(parameters=[Parameter(name=args.name, value=value)])
        result = call_service(s, name, cls, request, args.timeout).results[0]
    if not result.successful:
        raise CliError(f'Setting parameter failed: {result.reason}' if result.reason else
                       'Setting parameter failed')
    emit(args, 'Set parameter successful')
    return 0


COMMANDS = {'list': cmd_list, 'get': cmd_get, 'set': cmd_set}
