"""results/published/scale/: the published figures agree with their own runs and with the checks they claim."""

import json
import os
import statistics

from bench_scripts import ROOT

FOLDER = os.path.join(ROOT, 'results', 'published', 'scale')


def _read(name):
    with open(os.path.join(FOLDER, name)) as f:
        return json.loads(f.readline())


def test_the_partition_run_lost_and_repeated_nothing_and_sent_no_multicast():
    out = _read('partition.json')
    assert out['ok'] and out['hosts'] >= 3 and out['worker_hosts'] >= 2
    assert out['evaluations'] == out['budget'] and out['lost'] == 0 and out['repeated'] == 0
    assert out['recount_equal'] and out['multicast_packets'] == 0 and out['link_packets'] > 0
    assert out['partitions'] and all(p['down_s'] > out['episode_timeout'] for p in out['partitions'])
    assert all(p['w1_evaluations_after'] > 0 for p in out['partitions'])


def test_the_throughput_medians_are_those_of_the_runs():
    for name in sorted(os.listdir(FOLDER)):
        if not (name.startswith('throughput') and name.endswith('.jsonl')):
            continue
        with open(os.path.join(FOLDER, name)) as f:
            lines = [json.loads(line) for line in f if line.strip()]
        assert lines, name
        for line in lines:
            runs = line['runs']
            assert len(runs) >= 3 and all(r['workers'] == line['workers'] == r['workers_used'] for r in runs)
            assert all(r['evaluations'] == r['budget'] for r in runs)
            assert line['median_evaluations_per_second'] == statistics.median(r['evaluations_per_second']
                                                                              for r in runs)


def test_the_ask_ahead_comparison_has_five_seeds_or_more_a_side_and_its_tests():
    out = _read('ask_ahead.json')
    assert out['workers'][0] == 1 and out['workers'][1] >= 32 and out['seeds'] >= 5
    for metric, test in out['tests'].items():
        assert test['n'] == [out['seeds'], out['seeds']] and 0.0 <= test['p'] <= 1.0
        assert test['method'] == 'exact permutation'
        for side in ('1', str(out['workers'][1])):
            assert out['statistics'][side][metric]['median'] == statistics.median(out['values'][side][metric])


def test_the_idle_machine_throughput_recounts_and_feeds_32_workers_at_430_per_second_or_more():
    with open(os.path.join(FOLDER, 'throughput-e769673.json')) as f:
        bench = json.load(f)
    by_workers = {}
    for r in bench['runs']:
        assert r['evaluations'] == r['budget'] and r['workers'] == r['workers_used']
        by_workers.setdefault(str(r['workers']), []).append(r)
    assert set(by_workers) == set(bench['medians']) and '32' in by_workers and '64' in by_workers
    for n, runs in by_workers.items():
        assert len(runs) >= 3
        median = bench['medians'][n]
        assert median['evaluations_per_second'] == statistics.median(r['evaluations_per_second'] for r in runs)
        assert median['optimizer_cpu_ms_per_evaluation'] == statistics.median(
            r['optimizer_cpu_ms_per_evaluation'] for r in runs)
    assert bench['medians']['32']['evaluations_per_second'] >= 430
