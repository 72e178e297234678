"""``mtmb up``'s options for many hosts: Fast DDS's Discovery Server, and a host that runs workers only.

``--serve-discovery [ADDR:]PORT`` starts ``fast-discovery-server`` (shipped with the venv's Fast DDS) as one
more supervised child, server id 0, listening on ADDR (default: every interface) at PORT.
``--discovery-server ADDR:PORT[;ADDR:PORT...]`` sets ``ROS_DISCOVERY_SERVER`` for the launcher and every node
(the ROS-standard variable, which a user may also export instead); with ``--serve-discovery`` alone, the
nodes of this host use the server they start. The environment rules (super clients, the discovery range) are
:mod:`mtmb_ros.ros_env`'s.
"""

import ipaddress
import os
import sysconfig
from typing import Dict, List, Optional, Tuple

from mtmb_ros import ros_env
from mtmb_ros.cli.launch_plan import NodeSpec
from mtmb_ros.cli.ros_tools import CliError

DEFAULT_PORT = 11811        # Fast DDS's default discovery server port (UDP)
SERVER = 'fast-discovery-server'


def parse_listen(text: str) -> Tuple[str, int]:
    """Return (address, port) of ``--serve-discovery`` ``[ADDR:]PORT`` (address 0.0.0.0 when not given)."""
    addr, _, port = text.rpartition(':')
    addr = addr or '0.0.0.0'
    try:
        ipaddress.IPv4Address(addr)
        number = int(port)
    except ValueError:
        raise CliError(f'--serve-discovery: expected [IPv4 address:]port, got {text!r}') from None
    if not 0 < number < 65536:
        raise CliError(f'--serve-discovery: port {number} is not in 1..65535')
    return addr, number


def check_servers(text: str) -> str:
    """Return ``--discovery-server``'s list as given if every non-empty entry is ADDR:PORT or ADDR."""
    entries = text.split(';')
    if not any(e.strip() for e in entries):
        raise CliError('--discovery-server: expected ADDR:PORT[;ADDR:PORT...], got an empty list')
    for e in entries:
        host, _, port = e.strip().partition(':')
        if e.strip() and (not host or (port and not port.isdigit())):
            raise CliError(f'--discovery-server: {e!r} is not ADDR:PORT')
    return text


def server_command(addr: str, port: int) -> List[str]:
    """Return the command line of the venv's discovery server (its libraries are in the venv, not on its rpath)."""
    exe = os.path.join(ros_env.venv_prefix(), 'bin', SERVER)
    if not os.path.exists(exe):
        raise CliError(f'{exe} not found: the venv has no Fast DDS discovery server (`make venv`)')
    libs = [os.path.join(ros_env.venv_prefix(), 'lib'),
            os.path.join(sysconfig.get_paths()['purelib'], 'ros_fastrtps.libs')]
    return ['env', 'LD_LIBRARY_PATH=' + ':'.join(libs), exe, '-i', '0', '-l', addr, '-p', str(port)]


def server_spec(addr: str, port: int) -> NodeSpec:
    """Return the launch entry of the discovery server: a command with no node on the graph."""
    return NodeSpec(executable=SERVER, name='discovery_server', nodes=[], cmd=server_command(addr, port), ros=False)


def configure(env: Dict[str, str], servers: Optional[str], serve: Optional[str]) -> Optional[NodeSpec]:
    """Apply ``--discovery-server`` / ``--serve-discovery`` to env (the launcher's); return the server's spec.

    Raises CliError on a bad value, or on a discovery server with ``ROS_AUTOMATIC_DISCOVERY_RANGE=OFF``.
    """
    spec = None
    if serve:
        addr, port = parse_listen(serve)
        spec = server_spec(addr, port)
        if not servers and not env.get('ROS_DISCOVERY_SERVER'):
            servers = f"{'127.0.0.1' if addr == '0.0.0.0' else addr}:{port}"
    if servers:
        env['ROS_DISCOVERY_SERVER'] = check_servers(servers)
    problem = ros_env.discovery_problem(env)
    if problem:
        raise CliError(problem)
    ros_env.discovery_role(env, graph_reader=True)        # the launcher watches the whole graph
    return spec
