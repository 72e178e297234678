"""The decision rule of the paper-task comparison, its bootstrap ratio and the transfer read from logged parents."""

import json

import numpy as np
import pytest

from mtmb_ros.studies.comparison import campaign_decision as cd


def _cmp(t_ref, t_base, s_ref, s_base):
    return {'algorithms': {'mtmb': {'tasks_solved_pct': t_ref, 'solutions_per_solved_task': s_ref},
                           'random': {'tasks_solved_pct': t_base, 'solutions_per_solved_task': s_base}}}


def _counts(runs, per_task):
    return np.tile(np.asarray(per_task, dtype=float), (runs, 1))


def test_s_of_a_run_is_its_solution_cells_over_its_solved_tasks():
    c = np.array([[2, 0, 4, 0], [0, 0, 0, 0]])
    assert cd.s_of(c) == [3.0, None]
    assert cd.s_ratio(np.array([[6, 0, 6, 0]]), c[:1]) == 2.0


def test_the_bootstrap_ratio_resamples_situations_and_is_exact_when_every_situation_is_alike():
    a, b = _counts(5, [4, 2] * 10), _counts(5, [2, 1] * 10)
    boot = cd.bootstrap_ratio(a, b, resamples=200)
    assert boot['ratio'] == pytest.approx(2.0)
    assert boot['low'] == pytest.approx(2.0) and boot['high'] == pytest.approx(2.0)
    rng = np.random.default_rng(0)
    noisy = cd.bootstrap_ratio(rng.integers(0, 9, (5, 40)), rng.integers(0, 9, (5, 40)), resamples=500)
    assert noisy['low'] < noisy['ratio'] < noisy['high'] and noisy == cd.bootstrap_ratio(
        *(lambda r: (r.integers(0, 9, (5, 40)), r.integers(0, 9, (5, 40))))(np.random.default_rng(0)), resamples=500)


def test_the_verdicts_follow_the_rule_in_its_order():
    hi, lo = [70.0, 71.0, 72.0, 73.0, 74.0], [50.0, 51.0, 52.0, 53.0, 54.0]
    double = {'mtmb': _counts(5, [4, 4] * 20), 'random': _counts(5, [2, 2] * 20)}
    assert cd.decide(_cmp(hi, lo, [4.0] * 5, [2.0] * 5), double)['verdict'] == 'supported'
    # T not different, S twice with its interval above 1: one of the two holds
    d = cd.decide(_cmp(lo, lo, [4.0] * 5, [2.0] * 5), double)
    assert d['verdict'] == 'partial' and d['s_ratio']['low'] > 1
    # both hold but the ratio is 1.2
    small = {'mtmb': _counts(5, [6, 6] * 20), 'random': _counts(5, [5, 5] * 20)}
    assert cd.decide(_cmp(hi, lo, [6.0] * 5, [5.0] * 5), small)['verdict'] == 'partial'
    # random search ahead on T: rejected whatever else
    assert cd.decide(_cmp(lo, hi, [4.0] * 5, [2.0] * 5), double)['verdict'] == 'rejected'
    # neither T nor S, C not higher: rejected
    even = {'mtmb': _counts(5, [2, 2] * 20), 'random': _counts(5, [2, 2] * 20)}
    assert cd.decide(_cmp(lo, lo, [2.0] * 5, [2.0] * 5), even)['verdict'] == 'rejected'
    assert cd.decide(_cmp(lo, lo, [2.0] * 5, [2.0] * 5), {'mtmb': even['mtmb']}) is None


def test_transfer_counts_children_by_where_their_parents_come_from(tmp_path):
    rows = [{'n': 1, 'task': 0, 'situation': 0, 'origin': 'random', 'parents': [], 'fitness': 10.0, 'cells': [1, 2]},
            {'n': 2, 'task': 3, 'situation': 1, 'origin': 'random', 'parents': [], 'fitness': 5.0, 'cells': None},
            {'n': 3, 'task': 2, 'situation': 1, 'origin': 'variation', 'fitness': 10.0, 'cells': [0, 1],
             'parents': [{'task': 0, 'cell': [1, 2], 'evaluation': 1}, {'task': 0, 'cell': [1, 2], 'evaluation': 1}]},
            {'n': 4, 'task': 0, 'situation': 0, 'origin': 'variation', 'fitness': 4.0, 'cells': None,
             'parents': [{'task': 0, 'cell': [1, 2], 'evaluation': 1}, {'task': 2, 'cell': [0, 1], 'evaluation': 3}]},
            {'n': 5, 'task': 1, 'situation': 0, 'origin': 'variation', 'fitness': 4.0, 'cells': None}]
    folder = tmp_path / 'mtmb-r0'
    folder.mkdir()
    (folder / 'evaluations.jsonl').write_text(''.join(json.dumps(r) + '\n' for r in rows))
    tr = cd.transfer([str(folder)], [0.5, 0.1, 0.2, None], 10.0)
    assert tr['children'] == 2 and tr['without_parents'] == 1
    assert tr['both_other'] == {'children': 1, 'share': 0.5, 'solution_rate': 1.0, 'random_density': 0.2}
    assert tr['one_other'] == {'children': 1, 'share': 0.5, 'solution_rate': 0.0, 'random_density': 0.5}
    assert tr['same']['children'] == 0 and tr['same']['solution_rate'] is None


def test_a_verdict_on_fewer_runs_than_planned_says_it_is_provisional():
    from mtmb_ros.studies.comparison import campaign_report
    d = {'verdict': 'partial', 'reasons': ['T not different (p 0.667)'],
         'solution_cells': {'values': {'mtmb': [252, 247], 'random': [184, 191]}}}
    early = campaign_report.decision_lines({'decision': dict(d, runs={'mtmb': [2, 5], 'random': [2, 5]})})[0]
    assert 'provisional, on 2 of the 5 MTMB-MAP-Elites runs and 2 of the 5 Random search runs' in early
    done = campaign_report.decision_lines({'decision': dict(d, runs={'mtmb': [5, 5], 'random': [5, 5]})})[0]
    assert done.startswith('Decision rule (doc/reproduction.md): **partial**') and 'provisional' not in done
