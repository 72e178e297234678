"""The worker pool (no ROS): assignment, early results, refusals, timeouts, worker_timeout, with a fake clock."""

from types import SimpleNamespace

from mtmb_ros.experiment.pool import BENCH_FIRST, WorkerPool
from mtmb_ros.scenario.result import EpisodeResult


def ask(i):
    return SimpleNamespace(id=i)


def result(status):
    return EpisodeResult(0, 'right', (0.0, 1.0), 5.0, status)


def pool(*names, timeout=10.0):
    p = WorkerPool(timeout)
    for n in names:
        p.seen(n, True)
    return p


def test_assign_accept_result_and_the_worker_is_idle_again():
    p = pool('/a', '/b')
    assert p.idle(0.0) == ['/a', '/b']
    a = ask(0)
    p.assign('/a', a, 0.0)
    assert p.idle(0.0) == ['/b'] and p.running() == {'/a': a}
    assert p.accepted('/a', a, True, 7, '', 0.1) is None
    assert p.result('/a', 6, result('timeout'), 0.2) is None      # another episode: not ours
    out = p.result('/a', 7, result('fall'), 0.3)
    assert out == ('result', a, result('fall'))
    assert p.idle(0.3) == ['/a', '/b'] and p.running() == {}


def test_a_result_before_the_service_answer_is_kept_until_the_answer():
    p = pool('/a')
    a = ask(1)
    p.assign('/a', a, 0.0)
    assert p.result('/a', 9, result('fall'), 0.1) is None
    assert p.accepted('/a', a, True, 9, '', 0.2) == ('result', a, result('fall'))


def test_a_refusal_takes_back_and_benches_with_a_growing_back_off():
    p = pool('/a', '/b')
    a = ask(2)
    p.assign('/a', a, 0.0)
    kind, back, why = p.accepted('/a', a, False, 0, 'no controller: gone', 0.0)
    assert (kind, back) == ('take_back', a) and 'no controller' in why
    assert p.idle(0.0) == ['/b'] and p.idle(BENCH_FIRST) == ['/a', '/b']
    p.assign('/a', a, 10.0)
    p.accepted('/a', a, False, 0, 'busy', 10.0)
    assert p.idle(10.0 + BENCH_FIRST) == ['/b'] and '/a' in p.idle(10.0 + 2 * BENCH_FIRST)


def test_a_stale_answer_is_ignored():
    p = pool('/a')
    a, b = ask(3), ask(4)
    p.assign('/a', a, 0.0)
    p.tick(100.0)                   # timed out and taken back
    p.assign('/a', b, 200.0)
    assert p.accepted('/a', a, True, 5, '', 200.0) is None
    assert p.running() == {'/a': b}


def test_tick_takes_back_from_a_silent_or_vanished_worker():
    p = pool('/a', '/b', timeout=10.0)
    a, b = ask(5), ask(6)
    p.assign('/a', a, 0.0)
    p.assign('/b', b, 0.0)
    p.accepted('/a', a, True, 1, '', 0.0)
    p.accepted('/b', b, True, 1, '', 0.0)
    assert p.tick(5.0) == []
    p.seen('/b', False)
    assert p.tick(6.0) == [('/b', b, 'left the graph')]
    assert p.tick(10.5) == [('/a', a, 'no result after 10 s')]
    assert p.running() == {} and p.idle(10.5) == []     # /a benched, /b absent
    assert p.usable(10.5) == []


def test_worker_timeout_benches_the_worker_so_the_rerun_goes_elsewhere():
    p = pool('/a', '/b')
    a = ask(7)
    p.assign('/a', a, 0.0)
    p.accepted('/a', a, True, 3, '', 0.0)
    assert p.result('/a', 3, result('worker_timeout'), 2.0)[0] == 'result'
    assert p.idle(2.0) == ['/b']
    assert p.usable(2.0) == ['/b']


def test_a_success_resets_the_back_off():
    p = pool('/a')
    for i in range(3):
        a = ask(i)
        p.assign('/a', a, 100.0 * i)
        p.accepted('/a', a, False, 0, 'busy', 100.0 * i)
    assert p.slots['/a'].failures == 3
    a = ask(10)
    p.assign('/a', a, 1000.0)
    p.accepted('/a', a, True, 4, '', 1000.0)
    p.result('/a', 4, result('fall'), 1000.0)
    assert p.slots['/a'].failures == 0


def test_release_all_forgets_running_evaluations():
    p = pool('/a', '/b')
    a = ask(8)
    p.assign('/a', a, 0.0)
    assert p.release_all() == [('/a', a)]
    assert p.running() == {} and p.result('/a', 1, result('fall'), 0.0) is None
