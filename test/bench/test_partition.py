"""bench/partition.py, small: an experiment over three network-namespace hosts through a discovery server.

Three hosts on a bridge (root only: skipped with the reason otherwise): an optimizer host with the discovery
server, two worker hosts. One worker host's link goes down for longer than the episode timeout and comes back;
tcpdump (the multicast check is skipped without it: apt-get install tcpdump) records the links. The namespaces
and every process are gone afterwards, also on a failure (``netns_hosts.Hosts``).
"""

import argparse
import os
import sys

from bench_scripts import load, ROOT
import pytest
from ros_session import test_env as session_env


@pytest.fixture(scope='module')
def hosts_run(tmp_path_factory):
    netns = load('netns_hosts')
    why = netns.unavailable()
    if why:
        pytest.skip(f'no network namespaces here: {why}')
    sys.path.insert(0, os.path.join(ROOT, 'bench'))        # partition.py imports netns_hosts
    try:
        bench = load('partition')
    finally:
        sys.path.pop(0)
    args = argparse.Namespace(hosts=2, workers=2, budget=1500, situations=10, delay=0.05, episode_timeout=1.0,
                              partitions=1, down='3', seed=1)
    tmp = str(tmp_path_factory.mktemp('hosts'))
    out = bench.run(args, tmp, session_env())
    assert not [line for line in os.popen('ip netns list') if line.startswith(f'mtmb{os.getpid()}-')]
    return out


@pytest.mark.ros
def test_a_partition_longer_than_the_episode_timeout_loses_and_repeats_nothing(hosts_run):
    out = hosts_run
    assert out['hosts'] == 3 and out['workers'] == 4
    assert out['evaluations'] == out['budget'] == 1500
    assert out['lost'] == 0 and out['repeated'] == 0 and out['recount_equal']
    assert set(out['workers_used']) == {'/w1/worker_0', '/w1/worker_1', '/w2/worker_0', '/w2/worker_1'}
    (p,) = out['partitions']
    assert p['evaluations_during'] > 0                 # the other host went on
    assert p['w1_evaluations_after'] > 0               # the host's workers were used again once back
    assert out['taken_back'] >= 1                      # what w1 ran when its link went was run elsewhere


@pytest.mark.ros
def test_the_links_carry_no_multicast(hosts_run):
    if 'capture' in hosts_run:
        pytest.skip(hosts_run['capture'])
    assert hosts_run['link_packets'] > 0 and hosts_run['multicast_packets'] == 0
