"""The published comparison (results/published/reproduce125/) recounts from its committed logs."""

import gzip
import json
import os

import pytest

from mtmb_ros.studies.comparison import stats as comparison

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


CAMPAIGN = os.path.join(ROOT, 'results', 'published', 'comparison')


def _campaign_reports():
    return sorted(f for f in os.listdir(CAMPAIGN) if f.startswith('comparison-') and f.endswith('.json')) \
        if os.path.isdir(CAMPAIGN) else []


@pytest.mark.skipif(not os.path.exists(os.path.join(CAMPAIGN, 'campaign.json')), reason='nothing published')
def test_the_campaigns_finished_experiments_recount_from_their_committed_logs():
    # Every published experiment that is done: its log recounts to its summary; the reports' figures too.
    camp = json.load(open(os.path.join(CAMPAIGN, 'campaign.json')))
    tasks = 2 * int(camp['config']['experiment']['situations'])
    done = 0
    for rule in camp['config']['compare']['rule_sets']:
        folder = os.path.join(CAMPAIGN, rule)
        for name in sorted(os.listdir(folder)) if os.path.isdir(folder) else []:
            summary = json.load(open(os.path.join(folder, name, 'summary.json')))
            if summary['state'] != 'done':
                continue
            with gzip.open(os.path.join(folder, name, 'evaluations.jsonl.gz'), 'rt') as f:
                rows = [json.loads(line) for line in f]
            got = comparison.recount(rows, tasks, F_MAX)
            assert got['evaluations'] == summary['evaluations'] == summary['planned_evaluations'], name
            assert got['solutions'] == summary['solutions'] and got['tasks_solved'] == summary['tasks_solved']
            done += 1
    for report in _campaign_reports():
        cmp = json.load(open(os.path.join(CAMPAIGN, report)))
        assert report == f'comparison-{cmp["rule_set"]}.json' and cmp['tasks'] == tasks
        for label, row in cmp['algorithms'].items():
            for k, name in enumerate(row['folders']):
                with gzip.open(os.path.join(CAMPAIGN, cmp['rule_set'], name, 'evaluations.jsonl.gz'), 'rt') as f:
                    got = comparison.recount([json.loads(line) for line in f], tasks, F_MAX)
                assert got['tasks_solved_pct'] == pytest.approx(row['tasks_solved_pct'][k]), (label, name)
    assert done or not _campaign_reports()
