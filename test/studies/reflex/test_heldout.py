"""The held-out measures (``mtmb_ros.studies.reflex.heldout``): D-Reflex's rule, the wider one and both hands."""

import numpy as np
import pytest

from mtmb_ros.reflex.model import Choice, Selection
from mtmb_ros.studies.reflex.heldout import decode, encode, HeldOut, interval, measure, paired, picks

N = 5                                                     # a 5 x 5 right-hand grid, X-major
RIGHT = np.array([(x, z) for x in range(N) for z in range(N)], dtype=float)
BOTH = np.array([[0.0, 0.0, 1.0, 1.0], [2.0, 2.0, 3.0, 3.0]])


class Fixed:
    """A policy that answers the same contacts for every situation, with a hand rule."""

    def __init__(self, right, both, rule):
        self.right, self.both, self.rule = right, both, rule

    def select(self, features, candidates):
        assert candidates['right'] is RIGHT and candidates['both'] is BOTH    # asked among the held-out grids
        return Selection(Choice('right', tuple(self.right), 0.6), Choice('both', tuple(self.both), 0.5), self.rule)


def _maps():
    robust = np.zeros((N, N), bool)
    robust[0:3, 0:3] = True                  # cell (1, 1) saves with its 3 x 3 neighbourhood
    isolated = np.zeros((N, N), bool)
    isolated[4, 4] = True                    # a saving contact, no saving neighbourhood
    none = np.zeros((N, N), bool)
    return [robust.ravel(), isolated.ravel(), none.ravel(), none.ravel()]


def _held():
    both = [[False, True], [False, False], [True, False], [False, False]]
    return HeldOut(np.arange(8.0).reshape(4, 2), _maps(), both, RIGHT, BOTH, N)


def test_the_three_measures_count_their_own_avoidable_situations():
    held = _held()
    # The right-hand pick (1, 1) saves situation 0 only; the both-hands pick (contact 1) saves situation 0 only.
    m = measure(held, picks(Fixed((1.0, 1.0), BOTH[1], 'right'), held))
    assert (m['dreflex']['hits'], m['dreflex']['avoidable']) == (1, 1)          # situation 1 is not robust
    assert (m['wider']['hits'], m['wider']['avoidable']) == (1, 3)              # 0, 1 (isolated) and 2 (both)
    assert (m['both']['hits'], m['both']['avoidable']) == (1, 2)                # 0 and 2
    assert m['wider']['pct'] == pytest.approx(33.3)
    assert m['dreflex']['random_pct'] == pytest.approx(100.0 * 9 / 25)
    assert m['both']['random_pct'] == pytest.approx(50.0)
    # Offering both hands first changes the wider measure only: situation 0 is saved by either pick.
    m2 = measure(held, picks(Fixed((1.0, 1.0), BOTH[1], 'both'), held))
    assert m2['dreflex'] == m['dreflex'] and m2['both'] == m['both']
    assert m2['wider']['hits'] == 1
    m3 = measure(held, picks(Fixed((4.0, 4.0), BOTH[0], 'right'), held))       # the isolated contact
    assert (m3['dreflex']['hits'], m3['wider']['hits'], m3['both']['hits']) == (0, 1, 1)


def test_intervals_are_wilsons_and_empty_sets_give_none():
    lo, hi = interval(47, 62)
    assert lo < 100 * 47 / 62 < hi and (lo, hi) == (63.8, 84.8)       # the published 75.8% [63.8, 84.8]
    assert interval(0, 0) == []
    held = HeldOut(np.zeros((1, 2)), [np.zeros(N * N, bool)], [[False, False]], RIGHT, BOTH, N)
    m = measure(held, picks(Fixed((0.0, 0.0), BOTH[0], 'right'), held))
    assert all(m[k]['pct'] is None and m[k]['ci95'] == [] and m[k]['avoidable'] == 0 for k in m)


def test_outcomes_that_do_not_fit_the_grids_are_refused():
    with pytest.raises(ValueError, match='contacts a situation'):
        HeldOut(np.zeros((1, 2)), [np.zeros(N * N, bool)], [[False, False, True]], RIGHT, BOTH, N)
    with pytest.raises(ValueError, match='not 4'):
        HeldOut(np.zeros((1, 2)), [np.zeros(N * N, bool)], [[False, False]], RIGHT, BOTH, 4)
    with pytest.raises(ValueError, match='picks for'):
        measure(_held(), [])


def test_encoded_picks_recount_the_same_measures():
    held = _held()
    chosen = picks(Fixed((1.0, 1.0), BOTH[1], 'both'), held)
    e = encode(chosen)
    assert set(e['hands']) == {'b'} and len(e['right']) == len(held)
    assert decode(e) == chosen and measure(held, decode(e)) == measure(held, chosen)


def test_paired_counts_the_situations_one_pick_saves_and_the_other_does_not():
    held = _held()
    a = picks(Fixed((1.0, 1.0), BOTH[1], 'right'), held)        # saves 0 (right and both hands)
    b = picks(Fixed((4.0, 4.0), BOTH[0], 'right'), held)        # saves 1 (isolated) and 2 (both hands)
    c = paired(held, a, b)
    assert (c['dreflex']['a_only'], c['dreflex']['b_only'], c['dreflex']['both_save']) == (1, 0, 0)
    assert (c['wider']['a_only'], c['wider']['b_only']) == (1, 1) and c['wider']['p'] == 1.0
    assert (c['both']['a_only'], c['both']['b_only']) == (1, 1)
    assert paired(held, a, a)['dreflex'] == {'both_save': 1, 'a_only': 0, 'b_only': 0, 'p': 1.0}
    # Five discordant pairs all one way: the exact two-sided p is 2 / 2^5.
    many = HeldOut(np.zeros((5, 2)), [_maps()[0]] * 5, [[False, False]] * 5, RIGHT, BOTH, N)
    hit, miss = picks(Fixed((1.0, 1.0), BOTH[0], 'right'), many), picks(Fixed((4.0, 4.0), BOTH[0], 'right'), many)
    assert paired(many, hit, miss)['dreflex']['p'] == pytest.approx(0.0625)
    with pytest.raises(ValueError, match='picks for'):
        paired(held, a, b[:2])


def test_from_store_gives_the_situations_in_the_asked_order_and_names_the_missing(tmp_path):
    from types import SimpleNamespace

    from mtmb_ros.studies.reflex import store
    from mtmb_ros.studies.reflex.heldout import from_store
    sc = SimpleNamespace(command_x=(-0.5, 0.5), command_z=(0.5, 1.5))
    recs = [{'seed': s, 'situation': i, 'grid': 3, 'both_grid': 2, 'features': [float(10 * s + i)], 'describe': '',
             'episodes': 25, 'seconds': 1.0, 'right': [i == 0] * 9, 'both': [False] * 16}
            for s in (7, 8) for i in (0, 1)]
    store.write(str(tmp_path), 'k', recs)
    held = from_store(str(tmp_path), 'k', [[8, 1], [7, 0]], sc, n_right=3, n_both=2)
    assert held.features[:, 0].tolist() == [81.0, 70.0] and held.right[1].all() and not held.right[0].any()
    assert len(held.right_grid) == 9 and len(held.both_grid) == 16
    with pytest.raises(ValueError, match=r'lacks held-out situations \[\[7, 5\]\]'):
        from_store(str(tmp_path), 'k', [[7, 0], [7, 5]], sc, n_right=3, n_both=2)
