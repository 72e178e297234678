#!/usr/bin/env python3
"""Many hosts through a discovery server, and partitions: one experiment on hosts made of network namespaces.

    .venv/bin/python bench/partition.py --publish results/published/scale          # as published
    .venv/bin/python bench/partition.py --hosts 2 --partitions 0                     # the multi-host run alone

Hosts are network namespaces on a bridge (``bench/netns_hosts.py``; root): ``opt`` runs
``mtmb up --workers 0 --serve-discovery ADDR:11811`` (a Fast DDS discovery server and the optimizer), and each
worker host ``w<k>`` runs ``mtmb up --workers-only --namespace /w<k> --discovery-server ADDR:11811`` with the
same config file (analytic workers, ``--delay`` s an episode). Every process keeps the project's defaults
otherwise (its own ROS_DOMAIN_ID, ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST). One MTMB-MAP-Elites experiment
runs on the analytic family with ``experiment.episode_timeout`` = ``--episode-timeout``; during it, worker
host ``w1``'s link is taken down ``--partitions`` times for ``--down`` s (longer than the timeout) and brought
back. tcpdump records the bridge all along (skipped, and said, without tcpdump).

Checks, from the log (``evaluations.jsonl``): evaluations == budget, lost (asks of the budget never logged)
0, repeated (asks logged twice) 0, the log recounts to summary.json, and w1's workers have evaluations after
each partition ended; on the links: 0 multicast packets (IPv4 224.0.0.0/4 or any IPv6), and packets between
the hosts. One JSON line; ``--publish DIR`` writes it to DIR/partition.json.
"""

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time

import netns_hosts

from mtmb_ros import ros_env
from mtmb_ros.config import load_config
from mtmb_ros.experiment import results as res
from mtmb_ros.studies.comparison import stats as comparison

PORT = 11811


def parse(argv: list = None) -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    p.add_argument('--hosts', type=int, default=3, help='worker hosts (besides the optimizer host)')
    p.add_argument('--workers', type=int, default=2, help='workers per worker host')
    p.add_argument('--budget', type=int, default=3000)
    p.add_argument('--situations', type=int, default=10)
    p.add_argument('--delay', type=float, default=0.02, help='s of wall time per analytic episode')
    p.add_argument('--episode-timeout', type=float, default=2.0)
    p.add_argument('--partitions', type=int, default=2)
    p.add_argument('--down', default='6', help='s each partition lasts (> --episode-timeout), comma-separated: '
                   'the k-th partition takes the k-th value (the last one repeats)')
    p.add_argument('--seed', type=int, default=1)
    p.add_argument('--publish', default=None, metavar='DIR')
    return p.parse_args(argv)


def config_file(tmp: str, delay: float) -> str:
    """Write the one config file every host uses: the optimizer, and analytic workers per worker namespace."""
    cfg = {'launch': {'timeout': 240, 'nodes': [
        {'executable': 'optimizer_node', 'parameters': {'results_root': os.path.join(tmp, 'results')}},
        {'executable': 'analytic_worker', 'per_worker': True, 'parameters': {'delay': delay}}]}}
    path = os.path.join(tmp, 'scale.yaml')
    with open(path, 'w') as f:
        json.dump(cfg, f)
    return path


class Up:
    """One host's ``mtmb up``: its output, read in a thread."""

    def __init__(self, hosts: netns_hosts.Hosts, host: str, argv: list, env: dict, log: str) -> None:
        self.log = log
        self.proc = hosts.popen(host, argv, env=env, log=log)

    def text(self) -> str:
        with open(self.log, errors='replace') as f:
            return f.read()

    def wait_up(self, timeout: float) -> None:
        end = time.monotonic() + timeout
        while 'are up; Ctrl-C stops them' not in self.text():
            if self.proc.poll() is not None or time.monotonic() > end:
                raise RuntimeError(f'mtmb up did not come up ({self.log}):\n{self.text()[-3000:]}')
            time.sleep(0.2)


def count_rows(path: str) -> int:
    try:
        with open(path, 'rb') as f:
            return f.read().count(b'\n')
    except OSError:
        return 0


def start_ups(args: argparse.Namespace, hosts, tmp: str, env: dict, cfg: str, server: str) -> list:
    """Start ``mtmb up`` on every host (the optimizer and the discovery server on opt, workers on the others)."""
    mtmb = os.path.join(os.path.dirname(sys.executable), 'mtmb')
    ups = [Up(hosts, 'opt', [mtmb, 'up', '--config', cfg, '--workers', '0', '--serve-discovery', server,
                             '--log-dir', os.path.join(tmp, 'logs-opt')],
              dict(env, ROS_DISCOVERY_SERVER=server), os.path.join(tmp, 'up-opt.txt'))]
    for h in hosts.names[1:]:
        ups.append(Up(hosts, h, [mtmb, 'up', '--config', cfg, '--workers-only', '--workers', str(args.workers),
                                 '--namespace', f'/{h}', '--discovery-server', server,
                                 '--log-dir', os.path.join(tmp, f'logs-{h}')],
                      env, os.path.join(tmp, f'up-{h}.txt')))
    return ups


def cut_links(args: argparse.Namespace, hosts, log: str) -> list:
    """Take w1's link down ``--partitions`` times, at even shares of the budget, each for its ``--down`` time."""
    downs = [float(x) for x in str(args.down).split(',')]
    partitions = []
    for k in range(args.partitions):
        target = args.budget * (k + 1) // (args.partitions + 2)
        while count_rows(log) < target:
            time.sleep(0.05)
        hosts.link('w1', up=False)
        down_at, n_down = time.time(), count_rows(log)
        time.sleep(downs[min(k, len(downs) - 1)])
        hosts.link('w1', up=True)
        partitions.append({'host': 'w1', 'down_s': downs[min(k, len(downs) - 1)], 'down_at': down_at,
                           'up_at': time.time(), 'evaluations_at_down': n_down,
                           'evaluations_at_up': count_rows(log)})
    return partitions


def run_partitioned(args: argparse.Namespace, tmp: str, env: dict, names: list, out: dict, capture: bool) -> tuple:
    """Run the experiment on the hosts, cutting w1's link; return (folder, partitions, its start time).

    Adds the start-up and run times to ``out``; with ``capture``, records the links' packets.
    """
    mtmb = os.path.join(os.path.dirname(sys.executable), 'mtmb')
    cfg = config_file(tmp, args.delay)
    folder = os.path.join(tmp, 'results', 'partition')
    pcap = os.path.join(tmp, 'links.pcap')
    with netns_hosts.Hosts(names) as hosts:
        server = f"{hosts.addr['opt']}:{PORT}"
        cap = hosts.capture(pcap) if capture else None
        ups = start_ups(args, hosts, tmp, env, cfg, server)
        t0 = time.time()
        for u in ups:
            u.wait_up(300)
        out['start_s'] = round(time.time() - t0, 1)
        over = {'experiment': {'family': 'analytic', 'episode_timeout': args.episode_timeout,
                               'results_root': os.path.join(tmp, 'results')}}
        cli_env = dict(env, ROS_DISCOVERY_SERVER=server)
        wait_workers(hosts, mtmb, cli_env, args.hosts * args.workers)
        start = hosts.run('opt', [mtmb, 'experiment', 'start', '--algorithm', 'mtmb', '--budget', str(args.budget),
                                  '--situations', str(args.situations), '--seed', str(args.seed),
                                  '--set', json.dumps(over), '--results-dir', folder, '--timeout', '60'],
                          env=cli_env, timeout=120)
        if start.returncode:
            raise RuntimeError(f'start failed: {start.stdout} {start.stderr}')
        t_run = time.time()
        partitions = cut_links(args, hosts, os.path.join(folder, res.LOG))
        deadline = time.time() + 900
        while not done(folder):
            if time.time() > deadline or any(u.proc.poll() is not None for u in ups):
                raise RuntimeError('the experiment did not finish:\n' + ups[0].text()[-3000:])
            time.sleep(0.2)
        out['wall_s'] = round(time.time() - t_run, 1)
        if cap is not None:
            netns_hosts.stop_capture(cap)
    return folder, partitions, t_run


def run(args: argparse.Namespace, tmp: str, env: dict) -> dict:
    """Run the experiment on the namespaces; return the figures (see the module's docstring)."""
    names = ['opt'] + [f'w{k + 1}' for k in range(args.hosts)]
    pcap = os.path.join(tmp, 'links.pcap')
    capture = netns_hosts.tcpdump_missing() is None
    out: dict = {'bench': 'partition', 'hosts': len(names), 'worker_hosts': args.hosts,
                 'workers': args.hosts * args.workers, 'budget': args.budget, 'situations': args.situations,
                 'episode_timeout': args.episode_timeout, 'delay': args.delay}
    folder, partitions, t_run = run_partitioned(args, tmp, env, names, out, capture)
    rows = res.read_log(os.path.join(folder, res.LOG))
    summary = res.read_json(os.path.join(folder, 'summary.json'))
    again = comparison.recount(rows, int(summary['tasks']), load_config().scenario.max_time)
    asks = [r['ask'] for r in rows]
    for p in partitions:
        after = [r for r in rows if r['time'] > p['up_at'] and r['worker'].startswith('/w1/')]
        p['w1_evaluations_after'] = len(after)
        p['w1_back_after_s'] = round(min(r['time'] for r in after) - p['up_at'], 2) if after else None
        during = [r for r in rows if p['down_at'] < r['time'] < p['up_at']]
        p['evaluations_during'] = len(during)
        p['w1_evaluations_during'] = sum(r['worker'].startswith('/w1/') for r in during)
        p['down_at'] = round(p.pop('down_at') - t_run, 2)
        p['up_at'] = round(p.pop('up_at') - t_run, 2)
    out.update(evaluations=len(rows), lost=len(set(range(args.budget)) - set(asks)),
               repeated=len(asks) - len(set(asks)),
               recount_equal=(again['tasks_solved'] == summary['tasks_solved']
                              and again['solutions'] == summary['solutions']
                              and len(rows) == summary['evaluations']),
               workers_used=sorted({r['worker'] for r in rows}),
               taken_back=_node_logs(tmp).count('its evaluation runs again elsewhere'),
               partitions=partitions)
    if capture:
        out['link_packets'] = netns_hosts.count_packets(pcap)
        out['multicast_packets'] = netns_hosts.count_packets(pcap, netns_hosts.MULTICAST)
    else:
        out['capture'] = netns_hosts.tcpdump_missing()
    return out


def _node_logs(tmp: str) -> str:
    """Return the optimizer's log text (its warnings name every evaluation taken back)."""
    text = ''
    folder = os.path.join(tmp, 'logs-opt')
    for name in sorted(os.listdir(folder)) if os.path.isdir(folder) else ():
        if name.startswith('optimizer_node') and name.endswith('.log'):
            with open(os.path.join(folder, name), errors='replace') as f:
                text += f.read()
    return text


def wait_workers(hosts: netns_hosts.Hosts, mtmb: str, env: dict, n: int, timeout: float = 120.0) -> None:
    """Wait until the optimizer (on opt) counts n usable workers."""
    import re
    end = time.monotonic() + timeout
    while True:
        r = hosts.run('opt', [mtmb, 'experiment', 'status', '--timeout', '30'], env=env, timeout=90)
        seen = re.search(r'workers: (\d+)', r.stdout)
        if r.returncode == 0 and seen and int(seen.group(1)) >= n:
            return
        if time.monotonic() > end:
            raise RuntimeError(f'the optimizer did not see {n} workers: {r.stdout} {r.stderr}')
        time.sleep(1.0)


def done(folder: str) -> bool:
    try:
        return res.read_json(os.path.join(folder, 'summary.json')).get('state') == 'done'
    except (OSError, ValueError):
        return False


def ok(out: dict) -> bool:
    """Return whether a run's figures pass every check of the module's docstring."""
    back = all(p['w1_evaluations_after'] > 0 for p in out['partitions'])
    links = out.get('multicast_packets', 0) == 0 and out.get('link_packets', 1) > 0
    return (out['evaluations'] == out['budget'] and not out['lost'] and not out['repeated']
            and out['recount_equal'] and back and links)


def main() -> int:
    args = parse()
    why = netns_hosts.unavailable()
    if why:
        print(f'partition: cannot run here: {why}', file=sys.stderr)
        return 2
    import domain_coordinator
    tmp = tempfile.mkdtemp(prefix='mtmb-partition-')
    with domain_coordinator.domain_id(selector=ros_env.test_domain_ids()) as domain:
        env = ros_env.child_env(domain_id=domain, force_domain=True, ROS_LOG_DIR=os.path.join(tmp, 'roslog'))
        out = run(args, tmp, env)
    out.update(domain=domain, load=[round(x, 2) for x in os.getloadavg()], cpus=os.cpu_count(), commit=_commit(),
               date=time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime()))
    out['ok'] = ok(out)
    line = json.dumps(out)
    print(line, flush=True)
    if args.publish:
        os.makedirs(args.publish, exist_ok=True)
        with open(os.path.join(args.publish, 'partition.json'), 'w') as f:
            f.write(line + '\n')
    return 0 if out['ok'] else 1


def _commit() -> str:
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    return subprocess.run(['git', '-C', root, 'rev-parse', 'HEAD'], capture_output=True, text=True).stdout.strip()


if __name__ == '__main__':
    sys.exit(main())
