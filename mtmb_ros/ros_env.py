"""The ROS environment every process of the project runs with (no rclpy import here).

Network policy: DDS discovery stays on this machine unless the user widens it on purpose.
``ROS_AUTOMATIC_DISCOVERY_RANGE`` defaults to ``LOCALHOST`` and ``ROS_DOMAIN_ID`` to a fixed project domain
(:data:`PROJECT_DOMAIN_ID`); a value the user already set is kept. Call :func:`apply` before importing rclpy
(the ``mtmb`` script does), and pass :func:`child_env` to every subprocess that may start ROS.

With ``ROS_DISCOVERY_SERVER`` set (Fast DDS's Discovery Server, many hosts), every participant is a client of
the listed servers: discovery goes to those addresses only, by unicast. ``ROS_AUTOMATIC_DISCOVERY_RANGE`` still
defaults to LOCALHOST there: the rmw then drops the multicast locators, and the server's client settings, which
Fast DDS applies over the rmw's, reach the other hosts (``OFF`` would limit every process to itself: it is
refused, :func:`discovery_problem`). The processes that read the whole graph (the ``mtmb`` commands, and the
optimizer, which finds its workers by their services) are super clients (``ROS_SUPER_CLIENT=TRUE``); the
others are plain clients, which learn only what they match (:func:`discovery_role`).
"""

import os
import sys
from typing import Callable, Dict, Mapping, Optional

#: Domain id of the ``mtmb`` script and the nodes it starts, unless ``ROS_DOMAIN_ID`` is set.
PROJECT_DOMAIN_ID = 42

#: Discovery range unless ``ROS_AUTOMATIC_DISCOVERY_RANGE`` is set: LOCALHOST keeps DDS on loopback.
DEFAULT_DISCOVERY_RANGE = 'LOCALHOST'

#: Test sessions use domain ids in 1..TEST_DOMAIN_SPAN (never 0, never PROJECT_DOMAIN_ID).
TEST_DOMAIN_SPAN = 101


def venv_prefix() -> str:
    """Return the prefix the ROS wheels and mtmb_interfaces are installed into (this interpreter's)."""
    return sys.prefix


def defaults(domain_id: Optional[int] = None) -> Dict[str, str]:
    """Return the variables the project sets when they are unset (domain_id overrides the project default)."""
    return {
        'ROS_AUTOMATIC_DISCOVERY_RANGE': DEFAULT_DISCOVERY_RANGE,
        'ROS_DOMAIN_ID': str(PROJECT_DOMAIN_ID if domain_id is None else int(domain_id)),
        'AMENT_PREFIX_PATH': venv_prefix(),
    }


def child_env(base: Optional[Mapping[str, str]] = None, domain_id: Optional[int] = None,
              force_domain: bool = False, **extra: object) -> Dict[str, str]:
    """Return a copy of base (default: os.environ) with the project's ROS defaults filled in.

    Variables the user set are kept, except ``ROS_DOMAIN_ID`` when force_domain is true (tests use their own
    domain). An empty ``ROS_AUTOMATIC_DISCOVERY_RANGE`` counts as unset, since ROS reads it as the default,
    SUBNET. ``extra`` entries are set as given.
    """
    env = dict(os.environ if base is None else base)
    for key, value in defaults(domain_id).items():
        if not env.get(key):
            env[key] = value
    if force_domain and domain_id is not None:
        env['ROS_DOMAIN_ID'] = str(int(domain_id))
    env.update({k: str(v) for k, v in extra.items()})
    return env


def apply(domain_id: Optional[int] = None, force_domain: bool = False) -> Dict[str, str]:
    """Set the project's ROS defaults in os.environ (call before importing rclpy); return what was set."""
    env = child_env(domain_id=domain_id, force_domain=force_domain)
    changed = {k: v for k, v in env.items() if os.environ.get(k) != v}
    os.environ.update(changed)
    return changed


#: Nodes that read the whole graph: super clients of a discovery server (the ``mtmb`` commands are too).
GRAPH_READERS = ('optimizer_node',)


def discovery_problem(env: Optional[Mapping[str, str]] = None) -> Optional[str]:
    """Return why env's discovery settings cannot work (a discovery server with the range OFF), or None."""
    env = os.environ if env is None else env
    if env.get('ROS_DISCOVERY_SERVER') and env.get('ROS_AUTOMATIC_DISCOVERY_RANGE') == 'OFF':
        return ('ROS_AUTOMATIC_DISCOVERY_RANGE=OFF limits every process to itself, also with '
                'ROS_DISCOVERY_SERVER: leave it unset (LOCALHOST) or set LOCALHOST or SUBNET')
    return None


def discovery_role(env: Dict[str, str], graph_reader: bool) -> Dict[str, str]:
    """Set ``ROS_SUPER_CLIENT`` in env for a process that reads the whole graph or not (with a discovery server).

    Without ``ROS_DISCOVERY_SERVER`` nothing changes. Returns env.
    """
    if env.get('ROS_DISCOVERY_SERVER'):
        env['ROS_SUPER_CLIENT'] = 'TRUE' if graph_reader else 'FALSE'
    return env


def test_domain_id(pid: Optional[int] = None) -> int:
    """Return the pid-derived domain id of a test session: in 1..TEST_DOMAIN_SPAN, never 0 or 42.

    The start of :func:`test_domain_ids`' search, and the fallback without the domain coordinator.
    """
    free = [d for d in range(1, TEST_DOMAIN_SPAN + 1) if d != PROJECT_DOMAIN_ID]
    pid = os.getpid() if pid is None else pid
    return free[pid % len(free)]


def test_domain_ids(pid: Optional[int] = None) -> Callable[[], int]:
    """Return a selector for ``domain_coordinator.domain_id``: the domains from the pid's on, never 42.

    The coordinator reserves a domain for a process by binding a local port of its own per domain (nothing is
    sent), so test sessions on one machine (pytest-xdist workers, two checkouts) never share a domain.
    """
    free = [d for d in range(1, TEST_DOMAIN_SPAN + 1) if d != PROJECT_DOMAIN_ID]
    start = free.index(test_domain_id(pid))
    state = {'k': 0}

    def select() -> int:
        d = free[(start + state['k']) % len(free)]
        state['k'] += 1
        return d
    return select


def describe(env: Optional[Mapping[str, str]] = None) -> str:
    """Return a one-line summary of the ROS network settings in env (default: os.environ)."""
    env = os.environ if env is None else env
    parts = [f"ROS_DOMAIN_ID={env.get('ROS_DOMAIN_ID', '')}",
             f"ROS_AUTOMATIC_DISCOVERY_RANGE={env.get('ROS_AUTOMATIC_DISCOVERY_RANGE', '')}"]
    for key in ('ROS_STATIC_PEERS', 'ROS_DISCOVERY_SERVER'):
        if env.get(key):
            parts.append(f'{key}={env[key]}')
    return ' '.join(parts)
