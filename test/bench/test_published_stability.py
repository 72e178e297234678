"""The published friction study (results/published/stability/) recounts from its committed episodes."""

import json
import os

from bench_scripts import load
import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
RERUN = os.path.join(ROOT, 'results', 'published', 'stability', 'friction-comparison.json')


@pytest.mark.skipif(not os.path.exists(RERUN), reason='nothing published')
def test_the_published_friction_study_recounts_from_its_episodes():
    b = load('stability_rerun')
    data = json.load(open(RERUN))
    base = data['episodes']['base']
    for line in data['summary']:
        rows = data['episodes'][line['variant']]
        assert b.summary(line['variant'], line['set'], rows, base, line['f_max'], line['timeout']) == line
    lines = {line['variant']: line for line in data['summary']}
    # The base variant is the campaign's own physics: it reproduces every sampled episode of the stability files.
    assert all(lines['base'][s]['reproduced'] == lines['base'][s]['episodes'] for s in ('unstable', 'stable'))
