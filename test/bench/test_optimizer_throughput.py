"""bench/optimizer_throughput.py: its steady-state CPU figure, the growing log it counts, the optimizer's command."""

from bench_scripts import load


def _bench():
    return load('optimizer_throughput')


def test_cpu_per_evaluation_is_the_slope_between_10_and_90_percent_of_the_log():
    b = _bench()
    # 1000 evaluations; 2 ms of CPU each in the middle, a costly start and end left out.
    samples = [(0, 0.0), (50, 5.0), (100, 5.1), (500, 5.9), (900, 6.7), (950, 20.0), (1000, 30.0)]
    assert b.cpu_per_evaluation(samples, 1000) == 2.0
    assert b.cpu_per_evaluation([(0, 0.0), (1000, 1.0)], 1000) is None      # nothing inside the window


def test_the_line_counter_reads_a_growing_file_incrementally(tmp_path):
    b = _bench()
    path = tmp_path / 'log.jsonl'
    count = b.LineCounter(str(path))
    assert count() == 0                                  # not there yet
    path.write_text('a\nb\n')
    assert count() == 2
    with open(path, 'a') as f:
        f.write('c\nd')                                  # a torn last line is not counted
    assert count() == 3 and count.offset == len('a\nb\nc\nd')


def test_the_optimizer_is_restricted_to_its_workers_and_profiled_on_request():
    b = _bench()
    argv = b.optimizer_argv(['/worker_0', '/worker_1'], '/r')
    assert argv[-4:] == ['-p', 'results_root:=/r', '-p', "workers:=['/worker_0','/worker_1']"]
    assert 'cProfile' not in argv[2] and 'cProfile.run' in b.optimizer_argv(['/w'], '/r', '/p.prof')[2]
