"""``mtmb service list|type|call``: services on the graph, in ``ros2 service``'s formats."""

import argparse
from typing import Any

from mtmb_ros import msg_yaml
from mtmb_ros.cli.ros_tools import absolute, add_spin_time, call_service, CliError, emit, print_names, Session


def add_parser(sub: Any) -> None:
    """Add the ``service`` command and its verbs to the ``mtmb`` parser."""
    verbs = sub.add_parser('service', help='services').add_subparsers(dest='verb', required=True)
    p = verbs.add_parser('list', help='list services')
    p.add_argument('-t', '--show-types', action='store_true')
    p.add_argument('-c', '--count-services', action='store_true')
    p.add_argument('--include-hidden-services', dest='include_hidden', action='store_true')
    p.add_argument('--no-parameter-services', dest='no_params', action='store_true',
                   help="leave out every node's parameter and type-description services")
    add_spin_time(p)
    p = verbs.add_parser('type', help='type of a service')
    p.add_argument('service')
    p.add_argument('--timeout', type=float, default=5.0)
    p = verbs.add_parser('call', help='call a service with a request given as YAML')
    p.add_argument('service')
    p.add_argument('type', help='service type, e.g. std_srvs/srv/SetBool')
    p.add_argument('values', nargs='?', default='', help="YAML request, e.g. '{data: true}'")
    p.add_argument('--timeout', type=float, default=10.0, help='seconds to wait for the service and reply')


#: The services rclpy gives every node (parameters, type descriptions): ``--no-parameter-services`` hides them.
NODE_SERVICE_TYPES = ('rcl_interfaces/srv/', 'type_description_interfaces/srv/')


def cmd_list(args: argparse.Namespace) -> int:
    """mtmb service list [-t] [-c] [--no-parameter-services]."""
    def fetch(s: Session) -> Any:
        named = s.services(args.include_hidden)
        if args.no_params:
            named = {n: t for n, t in named.items() if not all(x.startswith(NODE_SERVICE_TYPES) for x in t)}
        return named
    return print_names(args, fetch, args.count_services)


def cmd_type(args: argparse.Namespace) -> int:
    """mtmb service type SERVICE."""
    service = absolute(args.service)
    with Session() as s:
        if not s.spin_until(lambda: service in s.services(), args.timeout):
            raise CliError(f"unknown service '{service}'")
        for t in s.services()[service]:
            emit(args, t)
    return 0


def cmd_call(args: argparse.Namespace) -> int:
    """mtmb service call SERVICE TYPE [YAML] [--timeout S]."""
    service = absolute(args.service)
    if msg_yaml.split_type(args.type)[1] != 'srv':
        raise CliError(f"'{args.type}' is not a service type (expected pkg/srv/Name)")
    srv_cls = msg_yaml.get_interface(args.type)
    request = msg_yaml.yaml_to_msg(srv_cls.Request, args.values)
    with Session() as s:
        emit(args, 'waiting for service to become available...')
        response = call_service(s, service, srv_cls, request, args.timeout)
    emit(args, f'requester: making request: {request!r}\n')
    emit(args, 'response:')
    emit(args, f'{response!r}\n')
    return 0


COMMANDS = {'list': cmd_list, 'type': cmd_type, 'call': cmd_call}
