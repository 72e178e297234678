"""bench/stability_rerun.py: its seeded strata and its per-variant summary (the run itself is the bench)."""

from bench_scripts import load


def _bench():
    return load('stability_rerun')


def _episode(fitness, situation=0):
    return {'situation': situation, 'hands': 'right', 'command': [0.1, 1.0], 'fitness': fitness, 'status': 'x'}


def test_sample_splits_saved_episodes_into_fallen_before_the_timeout_and_stable_seeded():
    b = _bench()
    eps = [_episode(f, k) for k, f in enumerate([3.0, 10.0, 12.5, 14.99, 15.0, 15.0, 15.0, 9.99])]
    picked = b.sample(eps, 10.0, 15.0, 2, seed=1)
    assert {e['fitness'] for e in picked['unstable']} <= {10.0, 12.5, 14.99} and len(picked['unstable']) == 2
    assert [e['fitness'] for e in picked['stable']] == [15.0, 15.0]
    assert picked == b.sample(eps, 10.0, 15.0, 2, seed=1)
    everything = b.sample(eps, 10.0, 15.0, 10, seed=1)     # fewer than asked: all of them, in file order
    assert [e['situation'] for e in everything['unstable']] == [1, 2, 3]
    assert [e['situation'] for e in everything['stable']] == [4, 5, 6]


class _Variant:
    def __init__(self, name, rows):
        self.name, self.overrides, self.rows = name, {'simulation': {'noslip_iterations': 10}}, rows


def _row(stratum, fitness, slide, cpu, simulated):
    return {'stratum': stratum, 'fitness': fitness, 'slide_m': slide, 'cpu_s': cpu, 'simulated_s': simulated}


def test_summary_counts_saved_and_stable_per_stratum_and_the_cost_against_the_base():
    b = _bench()
    base = _Variant('base', [_row('unstable', 12.0, 0.3, 1.0, 8.0), _row('stable', 15.0, 0.1, 1.0, 11.0)])
    v = _Variant('noslip', [_row('unstable', 15.0, 0.1, 3.0, 11.0), _row('unstable', 6.0, 0.9, 0.5, 2.0),
                            _row('stable', 15.0, 0.05, 2.0, 11.0)])
    s = b.summary(v, base, 10.0, 15.0)
    assert s['unstable'] == {'episodes': 2, 'saved_at_f_max': 1, 'stable_to_timeout': 1, 'median_slide_m': 0.1}
    assert s['stable'] == {'episodes': 1, 'saved_at_f_max': 1, 'stable_to_timeout': 1, 'median_slide_m': 0.05}
    assert s['cpu_per_simulated_s'] == round(5.5 / 24.0, 4) and s['cost_ratio'] == round((5.5 / 24) / (2 / 19), 3)
    assert b.summary(base, base, 10.0, 15.0)['cost_ratio'] == 1.0
