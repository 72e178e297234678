"""The published friction study (results/published/stability/) recounts from its committed episodes."""

import json
import os

from bench_scripts import load
import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
RERUN = os.path.join(ROOT, 'results', 'published', 'stability', 'friction-comparison.json')


@pytest.mark.skipif(not os.path.exists(RERUN), reason='nothing published')
def test_the_published_friction_study_recounts_and_its_rule_picks_the_default():
    from mtmb_ros.config import load_config
    b = load('stability_rerun')
    data = json.load(open(RERUN))
    base = data['episodes']['base']
    for line in data['summary']:
        rows = data['episodes'][line['variant']]
        assert b.summary(line['variant'], line['set'], rows, base, line['f_max'], line['timeout']) == line
    lines = {line['variant']: line for line in data['summary']}
    # The base variant is the campaign's own physics: every sampled solution is saved at 10 s again, every
    # unstable one falls before 15 s again and every stable one stands.
    u, s = lines['base']['unstable'], lines['base']['stable']
    assert u['saved_at_f_max'] == u['episodes'] and u['stable_to_timeout'] == 0
    assert s['saved_at_f_max'] == s['stable_to_timeout'] == s['episodes']
    # The rule of doc/fidelity.md picks the variant the file names, and it is the default's physics.
    chosen, _ = b.choose(data['summary'])
    assert chosen == data['chosen']['variant']
    sim = load_config().sim
    picked = lines[chosen]['set']['simulation']
    assert all(getattr(sim, k) == v for k, v in picked.items()) and picked
    assert lines[chosen]['late_fall_share'] <= 0.02
