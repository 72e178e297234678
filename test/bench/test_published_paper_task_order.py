"""The paper-task campaign's rules were committed before its first MTMB-MAP-Elites evaluation (git history).

doc/reproduction.md holds the command-box rule and the decision rule. The campaign's first run
(``provenance.json``) is at a commit whose doc/reproduction.md has both rules word for word as they are now,
and that commit is older than the first evaluation of every published MTMB-MAP-Elites log of the campaign.
"""

import gzip
import json
import os
import subprocess

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
FOLDER = os.path.join(ROOT, 'results', 'published', 'paper_task')
DOC = 'doc/reproduction.md'
#: Each rule: the text from its first line to its last, as doc/reproduction.md words it.
RULES = {'box': ('The paper sets X and Z "to broadly represent', "No algorithm's score takes part in the choice."),
         'decision': ('Applied to the headline rule set `arm_spheres`',
                      "Random search's T and S are reported beside the paper's 47.0% / 4.9 as a finding")}


def _git(*args):
    return subprocess.run(['git', '-C', ROOT, *args], capture_output=True, text=True, timeout=60)


def _rule(text, name):
    first, last = RULES[name]
    start = text.index(first)
    return text[start:text.index(last, start) + len(last)]


def _first_times():
    """Return the time of the first evaluation of each published MTMB-MAP-Elites log of the campaign."""
    times = {}
    for rule in sorted(os.listdir(FOLDER)):
        d = os.path.join(FOLDER, rule)
        for run in sorted(os.listdir(d)) if os.path.isdir(d) and rule != 'command_box' else ():
            log = os.path.join(d, run, 'evaluations.jsonl.gz')
            if run.startswith('mtmb-') and os.path.exists(log):
                with gzip.open(log, 'rt') as f:
                    line = f.readline()
                if line:            # a run just begun may have no row yet
                    times[f'{rule}/{run}'] = json.loads(line)['time']
    return times


@pytest.mark.skipif(not os.path.exists(os.path.join(FOLDER, 'provenance.json')), reason='nothing published')
def test_the_box_and_decision_rules_were_committed_before_the_first_mtmb_evaluation():
    first = json.load(open(os.path.join(FOLDER, 'provenance.json')))['runs'][0]
    shown = _git('show', f'{first["commit"]}:{DOC}')
    if shown.returncode:
        pytest.skip(f'no git history of {first["commit"][:7]} here: {shown.stderr.strip()}')
    now = open(os.path.join(ROOT, DOC)).read()
    for name in RULES:
        assert _rule(shown.stdout, name) == _rule(now, name), f'the {name} rule changed after the campaign began'
    committed = int(_git('show', '-s', '--format=%ct', first['commit']).stdout)
    times = _first_times()
    assert times and all(t > committed for t in times.values()), (committed, times)
