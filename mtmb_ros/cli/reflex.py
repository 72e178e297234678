"""``mtmb reflex request``: the ``select_contact`` request of a sampled Talos situation at its fault time.

``mtmb reflex request --situation-seed S --index I [--config FILE]`` samples situation I of seed S as the
experiments and ``mtmb render`` do (no ROS), simulates it to its fault time and prints the request as the YAML
that ``mtmb service call /select_contact mtmb_interfaces/srv/SelectContact`` takes: the 32 joint positions,
the base pose and the wall. ``--send`` sends it to ``/select_contact`` (a running ``reflex_node``), prints the
response and, per hand set, the ``mtmb render`` command of the episode that checks the returned contact.
"""

import argparse
from typing import Any, Dict, List, Optional, Sequence, Tuple, TYPE_CHECKING

from mtmb_ros.cli.ros_tools import CliError, emit, notice

if TYPE_CHECKING:
    from mtmb_ros.scenario.situation import SituationMeta

SERVICE = '/select_contact'
SRV_TYPE = 'mtmb_interfaces/srv/SelectContact'


def add_parser(sub: Any) -> None:
    """Add the ``reflex`` command and its verbs to the ``mtmb`` parser."""
    verbs = sub.add_parser('reflex', help='the learned reflex: requests of sampled situations').add_subparsers(
        dest='verb', required=True)
    p = verbs.add_parser('request', help="print (or --send) the select_contact request of a sampled situation")
    p.add_argument('--situation-seed', type=int, required=True, help='situation seed S (as mtmb render)')
    p.add_argument('--index', type=int, required=True, help='situation index I of seed S')
    p.add_argument('--config', help='YAML config file of the scenario (default: config/default.yaml)')
    p.add_argument('--send', action='store_true', help=f'call {SERVICE} with it and print the response')
    p.add_argument('--service', default=SERVICE, help=f'service name with --send (default {SERVICE})')
    p.add_argument('--timeout', type=float, default=10.0, help='with --send: seconds to wait for the reply')


def situation_request(config: Optional[str], seed: int, index: int) -> Tuple[Dict[str, object], 'SituationMeta']:
    """Return (the request fields, the situation's description) of situation ``index`` of ``seed``."""
    from mtmb_ros.cli.render import _evaluator
    from mtmb_ros.experiment.situations import sample_situation
    if index < 0:
        raise CliError(f'--index must be >= 0, got {index}')
    ev = _evaluator(config)
    try:
        s = sample_situation(index, seed, ev)
    except RuntimeError as e:
        raise CliError(str(e)) from None
    robot = s.snapshot.robot
    request = {'posture_q': [float(v) for v in robot.q], 'base_pose': [float(v) for v in robot.base_qpos],
               'wall_distance': float(s.wall.distance), 'wall_angle': float(s.wall.angle)}
    return request, s.describe()


def request_yaml(request: Dict[str, Any]) -> str:
    """Return the request as one line of flow YAML; floats print in full, so the node reads the same values."""
    def value(v: Any) -> str:
        return '[' + ', '.join(repr(float(x)) for x in v) + ']' if isinstance(v, list) else repr(float(v))
    return '{' + ', '.join(f'{k}: {value(v)}' for k, v in request.items()) + '}'


def render_command(seed: int, index: int, hands: str, command: Sequence[float], config: Optional[str]) -> str:
    """Return the ``mtmb render`` command of the episode of ``command`` in situation ``index`` of ``seed``."""
    cfg = f' --config {config}' if config else ''
    values = ' '.join(repr(float(c)) for c in command)
    return (f'mtmb render --situation-seed {seed} --situation {index} --hands {hands} --command {values}'
            f'{cfg} --out render/reflex-s{seed}-i{index}-{hands}')


def cmd_request(args: argparse.Namespace) -> int:
    """mtmb reflex request --situation-seed S --index I [--config FILE] [--send]."""
    request, described = situation_request(args.config, args.situation_seed, args.index)
    faults = ', '.join(f'{j} {k}' for j, k in described['faults'])
    notice(f'situation {args.index} of seed {args.situation_seed} at its fault time ({described["fault_time"]:g} s): '
           f'{faults}; wall {described["wall"]["distance"]:.3f} m, {described["wall"]["angle"]:+.3f} rad')
    if not args.send:
        emit(args, request_yaml(request))
        return 0
    from mtmb_interfaces.srv import SelectContact

    from mtmb_ros import msg_yaml
    from mtmb_ros.cli.ros_tools import absolute, call_service, Session
    msg = msg_yaml.dict_to_msg(SelectContact.Request, request)
    with Session() as s:
        response = call_service(s, absolute(args.service), SelectContact, msg, args.timeout)
    emit(args, msg_yaml.msg_to_yaml(response).rstrip('\n'))
    if not response.success:
        raise CliError(f'{args.service} refused the request: {response.message}')
    for line in check_commands(args, response):
        emit(args, line)
    return 0


def check_commands(args: argparse.Namespace, response: Any) -> List[str]:
    """Return the comment lines and ``mtmb render`` commands that check the returned contacts."""
    lines = ['# the episodes of the returned contacts (`timeout at 10.000 s` is saved; render.json has the events):']
    for hands, command in (('right', response.right_command), ('both', response.both_command)):
        lines.append(render_command(args.situation_seed, args.index, hands, list(command), args.config))
    return lines


COMMANDS = {'request': cmd_request}
