"""The published files that a campaign or a reproduction reads back are the documents their TypedDicts say."""

import json
import os
import re

import pytest
from typed_json import conform

from mtmb_ros.studies.comparison import documents as doc, reproduction

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))))
CAMPAIGN = os.path.join(ROOT, 'results', 'published', 'comparison')
REPRODUCTION = os.path.join(ROOT, 'results', 'published', 'reproduce125')


def _read(*path):
    with open(os.path.join(*path)) as f:
        return json.load(f)


@pytest.mark.skipif(not os.path.exists(os.path.join(CAMPAIGN, 'campaign.json')), reason='nothing published')
def test_the_published_campaigns_files_read_back_are_typed():
    # What a resumed campaign reads: its campaign.json, provenance.json and stability files.
    camp = _read(CAMPAIGN, 'campaign.json')
    conform(camp, doc.CampaignJson)
    conform(_read(CAMPAIGN, 'provenance.json'), doc.Provenance)
    for rule in camp['config']['compare']['rule_sets']:
        conform(_read(CAMPAIGN, f'stability-{rule}.json'), doc.StabilityFile)


@pytest.mark.skipif(not os.path.exists(os.path.join(REPRODUCTION, 'comparison.json')), reason='nothing published')
def test_the_published_reproductions_files_are_typed():
    conform(_read(REPRODUCTION, 'provenance.json'), reproduction.ReproductionProvenance)
    conform(_read(REPRODUCTION, 'stability.json'), reproduction.Stability)
    conform(_read(REPRODUCTION, 'comparison.json'), reproduction.ReproductionComparison)


def test_a_value_of_another_shape_is_named():
    run = {'commit': None, 'dirty': None, 'processes': 2, 'started': '2026-01-01T00:00:00Z', 'elapsed_s': 1.5}
    conform({'runs': [run]}, doc.Provenance)
    for bad, what in (({**run, 'processes': 2.5}, 'processes: 2.5 is no integer'),
                      ({**run, 'extra': 1}, "unknown ['extra']"), ({'commit': 'a'}, "missing ['dirty'")):
        with pytest.raises(AssertionError, match=re.escape(what)):
            conform({'runs': [bad]}, doc.Provenance)
