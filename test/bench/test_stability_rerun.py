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


def _row(stratum, fitness, slide, cpu, simulated, published=15.0):
    return {'stratum': stratum, 'fitness': fitness, 'slide_m': slide, 'cpu_s': cpu, 'simulated_s': simulated,
            'published_fitness': published, 'status': 'timeout' if fitness == 15.0 else 'fall'}


def test_summary_counts_saved_stable_late_falls_and_the_cost_against_the_base():
    b = _bench()
    base = [_row('unstable', 12.0, 0.3, 1.0, 8.0, 12.0), _row('stable', 15.0, 0.1, 1.0, 11.0)]
    rejected = {'stratum': 'stable', 'fitness': None, 'status': 'prefault_rejected', 'slide_m': None, 'cpu_s': 0.0,
                'simulated_s': 0.0, 'published_fitness': 15.0}
    v = [_row('unstable', 15.0, 0.1, 3.0, 11.0, 12.0), _row('unstable', 6.0, 0.9, 0.5, 2.0, 11.0),
         _row('unstable', 10.5, 0.2, 1.0, 6.5, 13.0), _row('stable', 15.0, 0.05, 2.0, 11.0), rejected]
    s = b.summary('noslip', {'simulation': {'noslip_iterations': 10}}, v, base, 10.0, 15.0)
    assert s['unstable'] == {'episodes': 3, 'prefault_rejected': 0, 'saved_at_f_max': 2, 'stable_to_timeout': 1,
                             'median_slide_m': 0.15, 'reproduced': 0}
    assert s['stable'] == {'episodes': 2, 'prefault_rejected': 1, 'saved_at_f_max': 1, 'stable_to_timeout': 1,
                           'median_slide_m': 0.05, 'reproduced': 1}
    assert (s['saved_at_f_max'], s['late_falls'], s['late_fall_share']) == (3, 1, round(1 / 3, 4))
    assert s['median_slide_m'] == 0.1
    assert s['cpu_per_simulated_s'] == round(6.5 / 30.5, 4) and s['cost_ratio'] == round((6.5 / 30.5) / (2 / 19), 3)
    b0 = b.summary('base', {}, base, base, 10.0, 15.0)
    assert b0['cost_ratio'] == 1.0 and b0['unstable']['reproduced'] == 1 and b0['late_falls'] == 1


def test_a_variant_is_a_name_and_a_mapping_of_overrides():
    import argparse
    import pytest
    b = _bench()
    over = {'simulation': {'noslip_iterations': 5}}
    assert b.parse_variant('ns={simulation: {noslip_iterations: 5}}') == ('ns', over)
    for bad in ('ns', 'base={simulation: {}}', 'ns=3'):
        with pytest.raises(argparse.ArgumentTypeError):
            b.parse_variant(bad)


def _line(name, late, slide, cost, **sim):
    return {'variant': name, 'set': {'simulation': sim} if sim else {}, 'late_fall_share': late,
            'median_slide_m': slide, 'cost_ratio': cost}


def test_the_choice_rule_takes_eligible_then_slide_then_cost_then_start_then_the_lighter_setting():
    b = _bench()
    lines = [_line('base', 0.3, 0.4, 1.0), _line('ns2', 0.05, 0.01, 1.02, noslip_iterations=2),
             _line('ns5', 0.0, 0.05, 1.05, noslip_iterations=5), _line('ns10', 0.0, 0.045, 1.10, noslip_iterations=10),
             _line('ns5t', 0.01, 0.046, 1.04, noslip_iterations=5, friction_from='touch'),
             _line('el10', 0.02, 0.09, 1.01, cone='elliptic', impratio=10.0)]
    # ns2 has too many late falls; ns5, ns10, ns5t slide within 1 cm of 0.045 (el10 does not); ns10 costs more
    # than 3% over 1.04; ns5 (start) wins over ns5t (touch)
    assert b.choose(lines)[0] == 'ns5'
    assert b.choose([x for x in lines if x['variant'] != 'ns5'])[0] == 'ns5t'
    none_ok = [_line('base', 0.3, 0.4, 1.0), _line('a', 0.1, 0.1, 1.0), _line('b', 0.05, 0.2, 1.0)]
    assert b.choose(none_ok)[0] == 'b'
