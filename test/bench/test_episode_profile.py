"""bench/episode_profile.py: how it spreads the QP solves over iteration brackets (the run itself is the bench)."""

from bench_scripts import load
import pytest


def _bench():
    return load('episode_profile')


def test_iteration_spread_shares_solves_and_time_by_bracket():
    b = _bench()
    # Eight 10-iteration solves of 10 us, one of 150 iterations (150 us) and one of 2000 (2 ms).
    solves = [(10, 1e-5)] * 8 + [(150, 1.5e-4), (2000, 2e-3)]
    s = b.iteration_spread(solves)
    assert s['solves'] == 10 and s['median'] == 10 and s['mean'] == pytest.approx(223.0)
    assert s['us_per_iteration'] == pytest.approx(1.0)
    by_from = {r['from']: r for r in s['brackets']}
    assert [r['from'] for r in s['brackets']] == list(b.BRACKETS) and s['brackets'][-1]['to'] is None
    assert by_from[0]['solves_pct'] == 80.0 and by_from[0]['time_pct'] == pytest.approx(3.6, abs=0.05)
    assert by_from[100]['solves_pct'] == 10.0 and by_from[1000]['time_pct'] == pytest.approx(89.7, abs=0.05)
    assert by_from[25]['solves_pct'] == 0.0 and sum(r['solves_pct'] for r in s['brackets']) == pytest.approx(100)
