"""Choosing the model on dense-grid validation situations (``mtmb_ros.reflex.grid_validation``)."""

import numpy as np
import pytest

from mtmb_ros.reflex import grid_validation as gvm
from mtmb_ros.reflex.grid_validation import GridValidation, policy_score


def test_policy_score_counts_the_avoidable_rows_whose_top_contact_saves():
    saved = np.array([[True, False, False],      # top contact 0 saves
                      [False, False, True],      # top contact 1 does not
                      [False, False, False],     # not avoidable: not counted
                      [False, True, True]])      # top contact 2 saves
    p = np.array([[0.9, 0.1, 0.2],
                  [0.1, 0.8, 0.7],
                  [0.5, 0.4, 0.3],
                  [0.6, 0.1, 0.7]])
    s = policy_score(p, saved)
    assert (s['saved'], s['avoidable'], s['share']) == (2, 3, 2 / 3)
    # Within-situation AUC: 1, 1/2 (0.7 beats 0.1, not 0.8), and 1/2 (0.7 > 0.6 > 0.1): their mean.
    assert s['rank_auc'] == pytest.approx((1.0 + 0.5 + 0.5) / 3)
    none = {'saved': 0, 'avoidable': 0, 'share': None, 'rank_auc': None}
    assert policy_score(np.ones((2, 3)), np.zeros((2, 3), bool)) == none
    assert policy_score(np.full((1, 2), 0.5), np.array([[True, False]]))['rank_auc'] == 0.5     # a tie is half


def test_best_saves_most_then_ranks_best_then_by_name():
    scores = {'b/x': {'saved': 3, 'rank_auc': 0.6}, 'a/x': {'saved': 3, 'rank_auc': 0.7},
              'c/x': {'saved': 2, 'rank_auc': 0.9}, 'd/x': {'saved': 3, 'rank_auc': 0.7}}
    assert gvm.best(scores) == 'a/x'


def test_a_validation_set_checks_its_shapes_and_counts_its_episodes():
    grids = {'right': np.zeros((4, 2)), 'both': np.zeros((16, 4))}
    recs = [{'features': [0.0, 1.0], 'right': [True, False, False, False], 'both': [False] * 16} for _ in range(3)]
    gv = GridValidation.from_records(recs, grids)
    assert len(gv) == 3 and gv.episodes == 3 * 20 and gv.saved['right'].dtype == bool
    with pytest.raises(ValueError, match=r'right outcomes have shape \(3, 3\), expected \(3, 4\)'):
        GridValidation(gv.features, grids, {'right': np.zeros((3, 3), bool), 'both': gv.saved['both']})
    with pytest.raises(ValueError, match='no both grid'):
        GridValidation(gv.features, {'right': grids['right']}, {'right': gv.saved['right']})


def test_the_hand_rule_counts_the_situations_each_rule_saves():
    # Two situations, two grid contacts per hand set. Situation 0: the right pick saves, the both pick does not,
    # and both is the more probable; situation 1: both picks save.
    p = {'right': np.array([[0.2, 0.1], [0.6, 0.1]]), 'both': np.array([[0.3, 0.9], [0.1, 0.5]])}
    saved = {'right': np.array([[True, False], [True, False]]), 'both': np.array([[True, False], [False, True]])}
    scores = gvm.hand_rule_scores(p, saved)
    assert scores == {'probability': 1, 'right': 2, 'both': 1}
    assert gvm.best_rule(scores) == 'right'
    assert gvm.best_rule({'probability': 2, 'right': 2, 'both': 2}) == 'probability'      # ties: the listed order


def test_a_selection_offers_the_contact_of_its_rule():
    from mtmb_ros.reflex.model import Choice, Selection
    r, b = Choice('right', (0.0, 1.0), 0.4), Choice('both', (0.0, 1.0, 0.2, 1.0), 0.6)
    assert Selection(r, b).best is b and Selection(r, b, 'right').best is r and Selection(r, b, 'both').best is b
    assert Selection(r, Choice('both', b.command, 0.4)).best is r             # a tie: one hand is simpler
