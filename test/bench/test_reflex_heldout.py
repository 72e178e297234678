"""bench/reflex_heldout.py: held-out measures of reflex models, read from the outcome store alone."""

import json

from bench_scripts import load
import numpy as np

from mtmb_ros.reflex import candidates as cand
from mtmb_ros.reflex.model import Choice, Selection
from mtmb_ros.studies.reflex import evaluation, store

reflex_heldout = load('reflex_heldout')


class Corner:
    """A stand-in model: always the first contact of each grid, the right hand first."""

    def select(self, features, candidates):
        return Selection(Choice('right', tuple(candidates['right'][0]), 0.9),
                         Choice('both', tuple(candidates['both'][0]), 0.1), 'probability')


def test_it_measures_each_model_on_the_stored_grids_and_lists_the_missing(tmp_path, monkeypatch, capsys):
    family = evaluation.Family('talos', 'config/reflex.yaml')
    n, b = 3, 2                                              # small grids: 3 x 3 right, 2^4 both
    robust = np.ones(n * n, bool)                            # every contact saves: D-Reflex-avoidable
    first_only = np.zeros(n * n, bool)
    first_only[0] = True                                     # only the corner saves: avoidable, not robust
    recs = [{'seed': 7, 'situation': i, 'grid': n, 'both_grid': b, 'features': [float(i)], 'describe': '',
             'episodes': n * n + b ** 4, 'seconds': 1.0, 'right': list(r), 'both': [i == 1] * b ** 4}
            for i, r in enumerate((robust, first_only))]
    store.write(str(tmp_path), family.key(), recs)
    monkeypatch.setattr(reflex_heldout.model, 'load_model', lambda path: Corner())
    out = tmp_path / 'heldout.jsonl'
    reflex_heldout.main(['--model', 'a.joblib', '--sets', '7:3', '--store', str(tmp_path), '--grid', str(n),
                         '--both-grid', str(b), '--out', str(out)])
    row = json.loads(out.read_text().splitlines()[0])
    assert row['missing'] == [[7, 2]] and row['key'] == family.key()
    m = row['measures']
    assert (m['dreflex']['hits'], m['dreflex']['avoidable']) == (1, 1)       # situation 0 only
    assert (m['wider']['hits'], m['wider']['avoidable']) == (2, 2)           # the corner saves both
    assert (m['both']['hits'], m['both']['avoidable']) == (1, 1)             # situation 1's both grid saves
    assert row['per_seed']['7'] == m
    assert [p['situation'] for p in row['picks']['7']] == [0, 1] and row['picks']['7'][1]['hands'] == 'right'
    assert len(cand.grid('both', family.cfg.scenario, b)) == b ** 4
    assert 'wider' in capsys.readouterr().out
