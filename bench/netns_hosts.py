"""Hosts on one machine: network namespaces on a bridge, for the multi-host tests and benches.

    with Hosts(['opt', 'w1', 'w2']) as hosts:
        proc = hosts.popen('w1', ['python3', ...], env=...)
        hosts.link('w1', up=False)          # a partition: w1's link is down
        hosts.link('w1', up=True)

Each host is a namespace ``mtmb<pid>-<host>`` with loopback up and one veth link to a bridge that lives in a
namespace of its own (``mtmb<pid>-sw``), with the address ``10.203.0.<k>/24`` (k = 1, 2, ...). Nothing is made
in the machine's own namespace, and IPv6 is off in every namespace (the kernel's own IPv6 multicast, router and
neighbour solicitations, would otherwise be on the links). :meth:`Hosts.capture` runs tcpdump on the bridge.
Leaving the ``with`` block stops every process started through it and deletes the namespaces, also on an
error; namespaces of a previous run whose process is gone are deleted on entry. Needs root and ``ip``
(iproute2); :func:`unavailable` says why not, for a test's skip.
"""

import os
import re
import shutil
import signal
import subprocess
import time
from typing import Dict, List, Optional, Sequence

SUBNET = '10.203.0'         # the project's own addresses, inside the namespaces only
PREFIX = 'mtmb'


def _ip(*args: str, check: bool = True) -> subprocess.CompletedProcess:
    return subprocess.run(['ip', *args], capture_output=True, text=True, check=check, timeout=30)


def unavailable() -> Optional[str]:
    """Return why network namespaces cannot be made here (not root, no ``ip``, no permission), or None."""
    if os.geteuid() != 0:
        return 'network namespaces need root'
    if shutil.which('ip') is None:
        return 'no `ip` command (iproute2)'
    name = f'{PREFIX}{os.getpid()}-probe'
    r = _ip('netns', 'add', name, check=False)
    if r.returncode:
        return f'`ip netns add` failed: {r.stderr.strip()}'
    _ip('netns', 'del', name, check=False)
    return None


def tcpdump_missing() -> Optional[str]:
    """Return why the links cannot be captured (no tcpdump), or None."""
    return None if shutil.which('tcpdump') else 'tcpdump is not installed (apt-get install tcpdump)'


def delete_stale() -> List[str]:
    """Delete the namespaces of earlier runs whose process is gone; return their names."""
    r = _ip('netns', 'list', check=False)
    gone = []
    for line in r.stdout.splitlines():
        m = re.match(rf'({PREFIX}(\d+)-\S+)', line)
        if m and not os.path.exists(f'/proc/{m.group(2)}'):
            _ip('netns', 'del', m.group(1), check=False)
            gone.append(m.group(1))
    return gone


class Hosts:
    """Network namespaces joined by a bridge; see the module's docstring."""

    def __init__(self, names: Sequence[str]) -> None:
        self.names = list(names)
        self.tag = f'{PREFIX}{os.getpid()}'
        self.switch = f'{self.tag}-sw'
        self.ns: Dict[str, str] = {h: f'{self.tag}-{h}' for h in self.names}
        self.addr: Dict[str, str] = {h: f'{SUBNET}.{k + 1}' for k, h in enumerate(self.names)}
        self.procs: List[subprocess.Popen] = []

    # -- set-up and clean-up ------------------------------------------------------------------------------
    def __enter__(self) -> 'Hosts':
        delete_stale()
        try:
            self._make()
        except BaseException:
            self.close()
            raise
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def _make(self) -> None:
        for ns in [self.switch, *self.ns.values()]:
            _ip('netns', 'add', ns)
            self.exec_quiet(ns, ['sysctl', '-q', '-w', 'net.ipv6.conf.all.disable_ipv6=1'])
            self.exec_quiet(ns, ['sysctl', '-q', '-w', 'net.ipv6.conf.default.disable_ipv6=1'])
            _ip('-n', ns, 'link', 'set', 'lo', 'up')
        _ip('-n', self.switch, 'link', 'add', 'br0', 'type', 'bridge', 'mcast_snooping', '0')   # no IGMP of its own
        for k, h in enumerate(self.names):
            port = f'p{k}'
            _ip('-n', self.switch, 'link', 'add', port, 'type', 'veth', 'peer', 'name', 'eth0', 'netns', self.ns[h])
            _ip('-n', self.switch, 'link', 'set', port, 'master', 'br0')
            _ip('-n', self.switch, 'link', 'set', port, 'up')
            _ip('-n', self.ns[h], 'addr', 'add', f'{self.addr[h]}/24', 'dev', 'eth0')
            _ip('-n', self.ns[h], 'link', 'set', 'eth0', 'up')
        _ip('-n', self.switch, 'link', 'set', 'br0', 'up')

    def exec_quiet(self, ns: str, argv: Sequence[str]) -> None:
        subprocess.run(['ip', 'netns', 'exec', ns, *argv], capture_output=True, check=True, timeout=30)

    def close(self) -> None:
        """Stop every process started here (SIGINT, then SIGKILL), then delete the namespaces."""
        for sig, wait in ((signal.SIGINT, 10.0), (signal.SIGKILL, 3.0)):
            alive = [p for p in self.procs if p.poll() is None]
            for p in alive:
                try:
                    os.killpg(p.pid, sig)
                except ProcessLookupError:
                    pass
            end = time.monotonic() + wait
            while time.monotonic() < end and any(p.poll() is None for p in alive):
                time.sleep(0.05)
        for p in self.procs:
            try:
                os.killpg(p.pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
            try:
                p.wait(timeout=2.0)
            except subprocess.TimeoutExpired:
                pass
        for ns in [*self.ns.values(), self.switch]:
            _ip('netns', 'del', ns, check=False)

    # -- use ----------------------------------------------------------------------------------------------
    def popen(self, host: str, argv: Sequence[str], env: Optional[Dict[str, str]] = None,
              log: Optional[str] = None) -> subprocess.Popen:
        """Start ``argv`` in ``host``'s namespace (own process group); output to ``log`` (or discarded)."""
        from mtmb_ros.procs import die_with_parent
        out = open(log, 'ab') if log else subprocess.DEVNULL
        ns = self.switch if host == 'switch' else self.ns[host]
        try:
            p = subprocess.Popen(['ip', 'netns', 'exec', ns, *argv], env=env, stdin=subprocess.DEVNULL,
                                 stdout=out, stderr=subprocess.STDOUT, start_new_session=True,
                                 preexec_fn=die_with_parent)
        finally:
            if log:
                out.close()
        self.procs.append(p)
        return p

    def run(self, host: str, argv: Sequence[str], env: Optional[Dict[str, str]] = None,
            timeout: float = 60.0) -> subprocess.CompletedProcess:
        """Run ``argv`` in ``host``'s namespace to its end; return the CompletedProcess (text)."""
        return subprocess.run(['ip', 'netns', 'exec', self.ns[host], *argv], env=env, capture_output=True,
                              text=True, timeout=timeout, stdin=subprocess.DEVNULL)

    def link(self, host: str, up: bool) -> None:
        """Bring ``host``'s link to the bridge down or up (its bridge port: the host sees its carrier go)."""
        port = f'p{self.names.index(host)}'
        _ip('-n', self.switch, 'link', 'set', port, 'up' if up else 'down')

    def capture(self, path: str) -> subprocess.Popen:
        """Start tcpdump on the bridge, writing every packet between the hosts to ``path`` (pcap)."""
        p = self.popen('switch', ['tcpdump', '-i', 'br0', '-n', '-U', '-w', path])
        time.sleep(0.5)     # tcpdump listens before anything is sent
        return p


def stop_capture(p: subprocess.Popen) -> None:
    """Stop a capture of :meth:`Hosts.capture` (its file is complete afterwards)."""
    if p.poll() is None:
        os.killpg(p.pid, signal.SIGINT)
        p.wait(timeout=10)


def count_packets(path: str, bpf: str = '') -> int:
    """Return the packets in the pcap file ``path`` (those matching ``bpf``, if given)."""
    r = subprocess.run(['tcpdump', '-n', '-r', path, *([bpf] if bpf else [])], capture_output=True, text=True,
                       timeout=60)
    return sum(1 for line in r.stdout.splitlines() if line.strip())


#: What counts as multicast on the links: IPv4 to 224.0.0.0/4 (DDS discovery, IGMP joins), and any IPv6.
MULTICAST = 'ip multicast or ip6'
