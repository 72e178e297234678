"""What bench/soak.py reports of its samples (mtmb_ros/studies/speed/soak.py), on hand-made samples."""

import pytest

from mtmb_ros.studies.speed.soak import summarize, table


def test_the_growth_runs_from_the_first_sample_after_the_warm_up_to_the_last_running_one():
    samples = [(0, True, {'opt': 900, 'w0': 500}, {'opt': (9, 3), 'w0': (5, 2)}),       # before the warm-up
               (10, False, {'opt': 950, 'w0': 500}, {'opt': (9, 3), 'w0': (5, 2)}),     # preparing: left out
               (12, True, {'opt': 1000, 'w0': 2048}, {'opt': (10, 4), 'w0': (6, 2)}),
               (50, True, {'opt': 1100, 'w0': 2048}, {'opt': (12, 4), 'w0': (6, 3)}),
               (100, True, {'opt': 1050, 'w0': 2048}, {'opt': (11, 4), 'w0': (6, 2)}),
               (100, False, {'opt': 9000, 'w0': 2048}, {'opt': (30, 9), 'w0': (6, 2)})]  # the final write
    s = summarize(samples, warmup=10)
    assert s['sampled_from_to'] == [12, 100]
    assert s['rss_growth_pct'] == {'opt': 5.0, 'w0': 0.0}
    assert s['rss_mb'] == {'opt': [round(1000 / 1024, 1), round(1050 / 1024, 1)], 'w0': [2.0, 2.0]}
    # [at the start, at the end, min, max] over the running samples from the start on.
    assert s['fds'] == {'opt': [10, 11, 10, 12], 'w0': [6, 6, 6, 6]}
    assert s['threads'] == {'opt': [4, 4, 4, 4], 'w0': [2, 2, 2, 3]}
    lines = table(s)
    assert lines[0].split() == ['process', 'RSS', 'at', '12', 'RSS', 'at', '100', 'growth']
    assert lines[1].split() == ['opt', '1.0', 'MB', '1.0', 'MB', '5.00%'] and lines[2].endswith('0.00%')


def test_a_process_without_memory_at_the_end_has_no_growth_and_no_sample_after_the_warm_up_is_an_error():
    samples = [(5, True, {'opt': 1000, 'w0': 800}, {'opt': (9, 3), 'w0': (5, 2)}),
               (9, True, {'opt': 1200, 'w0': 0}, {'opt': (9, 3), 'w0': (4, 2)})]
    s = summarize(samples, warmup=1)
    assert s['rss_growth_pct'] == {'opt': 20.0} and s['fds']['w0'] == [5, 4, 4, 5]
    with pytest.raises(StopIteration):
        summarize(samples, warmup=20)
