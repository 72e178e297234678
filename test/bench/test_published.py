"""The published comparison (results/published/reproduce125/) recounts from its committed logs."""

import gzip
import json
import os

import pytest

from mtmb_ros.experiment import comparison

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
PUBLISHED = os.path.join(ROOT, 'results', 'published', 'reproduce125')
F_MAX = 10.0


@pytest.mark.skipif(not os.path.exists(os.path.join(PUBLISHED, 'comparison.json')), reason='nothing published')
def test_the_published_metrics_recount_from_the_committed_logs():
    cmp = json.load(open(os.path.join(PUBLISHED, 'comparison.json')))
    assert cmp['evaluations_per_task'] == 125 and cmp['tasks'] >= 12 and cmp['replications'] >= 3
    assert set(cmp['algorithms']) == {'mtmb', 'random', 'grid', 'taskwise'}
    for row in cmp['algorithms'].values():
        assert len(row['folders']) >= 3
        for k, folder in enumerate(row['folders']):
            with gzip.open(os.path.join(PUBLISHED, folder, 'evaluations.jsonl.gz'), 'rt') as f:
                rows = [json.loads(line) for line in f]
            summary = json.load(open(os.path.join(PUBLISHED, folder, 'summary.json')))
            got = comparison.recount(rows, cmp['tasks'], F_MAX)
            assert got['evaluations'] == summary['evaluations'] and summary['state'] == 'done'
            assert got['tasks_solved_pct'] == pytest.approx(row['tasks_solved_pct'][k])
            assert got['solutions'] == summary['solutions']
            if row['solutions_per_solved_task'][k] is not None:
                assert got['solutions_per_solved_task'] == pytest.approx(row['solutions_per_solved_task'][k])
            assert got['solved_tasks'] == [t['task'] for t in summary['per_task'] if t['solutions']]
