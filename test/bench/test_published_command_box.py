"""The published command-box probe (results/published/paper_task/command_box/) recounts from its episodes."""

import gzip
import json
import os

from bench_scripts import load
import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
FOLDER = os.path.join(ROOT, 'results', 'published', 'paper_task', 'command_box')


@pytest.mark.skipif(not os.path.exists(os.path.join(FOLDER, 'box.json')), reason='nothing published')
def test_the_published_box_is_the_rules_box_of_its_episodes_and_the_paper_task_configuration_uses_it():
    import argparse
    from mtmb_ros.config import load_config
    b = load('command_box')
    result = json.load(open(os.path.join(FOLDER, 'box.json')))
    with gzip.open(os.path.join(FOLDER, 'episodes.jsonl.gz'), 'rt') as f:
        rows = [json.loads(line) for line in f]
    args = argparse.Namespace(**result['rule'])
    again = b.analyse(rows, args, tuple(map(tuple, result['old_box'])), 0.2, 10.0)
    for key in ('episodes', 'reached_points', 'box', 'share_inside_box', 'share_inside_old_box', 'reached_quantiles',
                'solution_rates'):
        assert json.loads(json.dumps(again[key])) == result[key], key
    assert result['share_inside_box'] >= 0.99 and result['episodes'] == 1600
    sc = load_config(os.path.join(ROOT, 'config', 'paper_task.yaml')).scenario
    assert [list(sc.command_x), list(sc.command_z)] == [list(v) for v in result['box']]
