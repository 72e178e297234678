"""The published stability re-run (results/published/stability/) recounts from its committed episodes."""

import json
import os

from bench_scripts import load
import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
RERUN = os.path.join(ROOT, 'results', 'published', 'stability', 'rerun-reproduce125.json')


class _Variant:
    def __init__(self, line, rows):
        self.name, self.overrides, self.rows = line['variant'], line['set'], rows


@pytest.mark.skipif(not os.path.exists(RERUN), reason='nothing published')
def test_the_published_stability_rerun_recounts_from_its_episodes():
    b = load('stability_rerun')
    data = json.load(open(RERUN))
    lines = {line['variant']: line for line in data['summary']}
    base = _Variant(lines['base'], data['episodes']['base'])
    for name, line in lines.items():
        v = _Variant(line, data['episodes'][name])
        assert b.summary(v, base, line['f_max'], line['timeout']) == line
    assert lines['base']['unstable']['stable_to_timeout'] == 0 < lines['noslip10']['unstable']['stable_to_timeout']
