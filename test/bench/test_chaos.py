"""bench/chaos.py: its seeded kill schedule and the processes each kill targets (the run itself is the bench)."""

from bench_scripts import load
import numpy as np


def _bench():
    return load('chaos')


def test_the_schedule_is_seeded_spread_and_starts_in_the_preparation():
    b = _bench()
    a, c = b.schedule(np.random.default_rng(3), 12, 300.0), b.schedule(np.random.default_rng(3), 12, 300.0)
    assert a == c and len(a) == 12
    times = [t for t, _, _ in a]
    assert times == sorted(times) and times[0] <= 1.0 and times[-1] <= 300.0
    assert {target for _, target, _ in a} <= set(b.TARGETS) and {w for _, _, w in a} <= {0, 1}


def test_a_kill_hits_the_current_process_groups_of_its_target(monkeypatch):
    b = _bench()
    killed = []
    monkeypatch.setattr(b.os, 'killpg', lambda pid, sig: killed.append(pid))
    monkeypatch.setattr(b, 'alive', lambda pid: True)

    class Fake:
        pids = {'/optimizer_node': 10, '/worker_1/sim_node': 11, '/worker_1/wbc_node': 12,
                '/worker_0/analytic_worker': 13}
    assert b.kill(Fake(), 'worker', 1, 'talos') == ['/worker_1/sim_node', '/worker_1/wbc_node']
    assert b.kill(Fake(), 'optimizer_node', 0, 'talos') == ['/optimizer_node']
    assert b.kill(Fake(), 'sim_node', 0, 'analytic') == ['/worker_0/analytic_worker']
    assert killed == [11, 12, 10, 13]
