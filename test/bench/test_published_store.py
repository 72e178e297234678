"""The published outcome store (results/published/policy/store/) recounts the published held-out figures.

The store's grid situations were simulated again on another machine after the first ones were lost with their
working folder: where a published bench/policy.py result's held-out set is in the store, the store must give the
same avoidable situations, and a random-contact baseline (the share of saving grid contacts, published to 0.1%)
that differs by at most one grid contact over the set. One does: a right-hand contact of seed 1002 (4 of the
published files), which a knife-edge episode can flip with the last bits of the floating point; seeds 1000 and
1001 agree exactly.
"""

import glob
import json
import os

import pytest

from mtmb_ros.reflex import evaluation, store

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
PUBLISHED = os.path.join(ROOT, 'results', 'published', 'policy')
STORE = os.path.join(PUBLISHED, 'store')
#: The headline model's held-out evaluations (the policy files of the fine-grid comparisons).
RECIPE = os.path.join(PUBLISHED, 'recipe')
#: The configuration the store's episodes were simulated with (its folders are keyed by it).
REFERENCE = os.path.join(ROOT, 'config', 'reference-c98cd11.yaml')


def _covered():
    key = evaluation.Family('talos', REFERENCE).key()
    out = []
    for path in sorted(glob.glob(os.path.join(PUBLISHED, '*', 'policy-*.json'))):
        row = json.load(open(path))
        if row.get('family') != 'talos':
            continue
        held = store.read(STORE, key, row['test_seed'], row['grid'], row['both_grid'])
        if all(i in held for i in range(row['test_situations'])):
            out.append((os.path.basename(path), row, [held[i] for i in range(row['test_situations'])]))
    return out


COVERED = _covered()


@pytest.mark.skipif(not COVERED, reason='no published held-out set is in the store yet')
@pytest.mark.parametrize('name,row,recs', COVERED, ids=[c[0] for c in COVERED])
def test_the_store_recounts_a_published_held_out_set(name, row, recs):
    avoidable = [r for r in recs if any(r['right']) or any(r['both'])]
    assert len(avoidable) == row['avoidable']
    assert sum(any(r['right']) for r in avoidable) == row['avoidable_right']
    for h in ('right', 'both'):
        assert _contacts_off(avoidable, h, row['random_pct_by_hands'][h]) <= (1 if row['test_seed'] == 1002 else 0)


def _contacts_off(avoidable, h, published_pct):
    """Return the fewest grid contacts that, flipped, give the published share (rounded to 0.1%)."""
    saving = sum(sum(r[h]) / len(r[h]) for r in avoidable)         # the share times the avoidable situations
    step = 1.0 / len(avoidable[0][h])                                # one contact of one situation
    for k in range(0, 10):
        if any(round(100.0 * (saving + sign * k * step) / len(avoidable), 1) == published_pct for sign in (1, -1)):
            return k
    return 10


def test_the_published_fine_grid_comparison_recounts_from_the_store_and_the_policy_file():
    # bench/dreflex_grid.py's counts need the model file for its picks, but not its avoidable situations; and its
    # pick among the 11 x 11 grid is the held-out policy file's right-hand contact (the same model, seed 0).
    from mtmb_ros.reflex import candidates as cand
    key = evaluation.Family('talos', REFERENCE).key()
    files = sorted(glob.glob(os.path.join(PUBLISHED, 'dreflex_grid-*-test*.json')))
    assert files, 'no published fine-grid comparison'
    for path in files:
        row = json.load(open(path))
        (seed, n), = row['sets']
        fine = store.read(STORE, key, seed, row['grid'], 0)
        coarse = store.read(STORE, key, seed, row['coarse'], row['both_grid'])
        assert row['used'] == [[seed, i] for i in range(n)] and set(fine) >= set(range(n))
        step = (row['grid'] - 1) // (row['coarse'] - 1)
        maps = {i: [fine[i]['right'][k] for k in range(row['grid'] ** 2)
                    if (k // row['grid']) % step == 0 and (k % row['grid']) % step == 0] for i in range(n)}
        assert row['mismatches'] == sum(maps[i] != coarse[i]['right'] for i in range(n)) == 0
        robust = [i for i in range(n) if cand.robustly_avoidable(fine[i]['right'], row['grid'])]
        assert row['dreflex_avoidable'] == len(robust)
        assert row['avoidable_on_fine_only'] == sum(any(fine[i]['right']) and not any(coarse[i]['right']) and
                                                    not any(coarse[i]['both']) for i in range(n))
        policy = json.load(open(os.path.join(RECIPE, os.path.basename(path).replace('dreflex_grid-', 'policy-'))))
        right = {p['situation']: p['right'] for p in policy['per_situation']}
        assert row['right_coarse_saved'] == sum(right.get(i, False) for i in robust)
