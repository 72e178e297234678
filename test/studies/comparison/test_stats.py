"""The comparison's statistics and tests (mtmb_ros/studies/comparison/stats.py), on hand-made summaries."""

import json
import math

import pytest

from mtmb_ros.studies.comparison import stats as cmp


def test_describe_gives_mean_std_median_and_quartiles():
    st = cmp.describe([10.0, 20.0, 30.0, None])
    assert st['n'] == 3 and st['mean'] == pytest.approx(20.0) and st['std'] == pytest.approx(10.0)
    assert (st['q25'], st['median'], st['q75']) == pytest.approx((15.0, 20.0, 25.0))
    assert cmp.describe([None])['mean'] is None


def test_smallest_p_and_replications_needed():
    # Exact two-sided Mann-Whitney: the most extreme of C(6, 3) = 20 arrangements, on both sides.
    assert cmp.smallest_p(3, 3) == pytest.approx(0.1)
    assert cmp.smallest_p(4, 4) == pytest.approx(2 / 70)
    assert cmp.min_replications(0.05) == 4
    assert cmp.smallest_p(0, 3) == 1.0


def test_mann_whitney_is_exact_for_small_samples_with_ties():
    t = cmp.mann_whitney([1.0, 2.0, 3.0], [4.0, 5.0, 6.0])
    assert t['u'] == 0.0 and t['p'] == pytest.approx(0.1) and t['method'] == 'exact permutation'
    # Ties: the exact permutation p (counted over the 20 splits of the pooled values), not a normal approximation.
    a, b = [1.0, 2.0, 2.0], [2.0, 5.0, 6.0]
    t = cmp.mann_whitney(a, b)
    pooled = a + b
    from itertools import combinations

    def u(x, y):
        return sum((xi > yi) + 0.5 * (xi == yi) for xi in x for yi in y)
    observed = abs(u(a, b) - 4.5)
    splits = [(list(c), [pooled[i] for i in range(6) if i not in c]) for c in combinations(range(6), 3)]
    extreme = sum(abs(u([pooled[i] for i in x], y) - 4.5) >= observed - 1e-12 for x, y in splits)
    assert t['u'] == u(a, b) and t['p'] == pytest.approx(extreme / 20)
    # Identical samples: no evidence at all.
    assert cmp.mann_whitney([2.0, 2.0, 2.0], [2.0, 2.0, 2.0])['p'] == pytest.approx(1.0)
    # Undefined values are dropped; an empty side gives no p.
    assert cmp.mann_whitney([None, 1.0], [2.0])['n'] == [1, 1]
    assert cmp.mann_whitney([None], [2.0])['p'] is None


def _summary(tmp_path, name, solved_pct, solved, sols):
    folder = tmp_path / name
    folder.mkdir()
    per_task = [{'task': t, 'solutions': 1 if t < solved else 0} for t in range(4)]
    (folder / 'summary.json').write_text(json.dumps({
        'tasks': 4, 'budget': 500, 'situation_seed': 0, 'family': 'talos', 'evaluations': 500, 'state': 'done',
        'tasks_solved_pct': solved_pct, 'tasks_solved': solved, 'solutions_per_solved_task': sols,
        'per_task': per_task, 'mean_episode_wall_time': 0.5}))
    return str(folder)


def test_compare_tests_the_reference_against_each_baseline(tmp_path):
    folders = {
        'mtmb': [_summary(tmp_path, f'mtmb-r{r}', 75.0, 3, 4.0 + r) for r in range(3)],
        'random': [_summary(tmp_path, f'random-r{r}', 25.0 * r, r, 1.0 if r else 0.0) for r in range(3)],
    }
    c = cmp.compare(folders)
    assert c['tasks'] == 4 and c['evaluations_per_task'] == 125 and c['replications'] == 3
    rnd = c['algorithms']['random']
    # A replication with no solved task has no solutions per solved task: None, left out of the statistics.
    assert rnd['solutions_per_solved_task'] == [None, 1.0, 1.0]
    assert rnd['statistics']['solutions_per_solved_task']['n'] == 2
    assert rnd['folders'] == ['random-r0', 'random-r1', 'random-r2'] and rnd['solved_tasks'] == [0, 1]
    t = c['tests']['tasks_solved_pct']['random']
    assert t['p'] == pytest.approx(0.1) and t['u'] == 9.0
    assert c['tests']['solutions_per_solved_task']['random']['n'] == [3, 2]
    assert 'mtmb' not in c['tests']['tasks_solved_pct']
    lines = cmp.table(c)
    assert lines[2].startswith('| MTMB-MAP-Elites | 3 | 75.0 +- 0.0; 75.0 [75.0, 75.0] |')
    assert '| 0.1 |' in lines[3] and '(2 runs with a solved task)' in lines[3]
    text = cmp.conclusion(c)
    assert 'no difference can be significant at 0.05' in text and '4 per algorithm' in text


def test_conclusion_names_the_significant_differences():
    c = {'reference': 'mtmb', 'replications': 5, 'tests': {
        'tasks_solved_pct': {'grid': {'p': 0.008, 'smallest_p': 2 / math.comb(10, 5)}},
        'solutions_per_solved_task': {'grid': {'p': 0.3, 'smallest_p': 2 / math.comb(10, 5)}}}}
    text = cmp.conclusion(c)
    assert '% tasks solved against Grid search (p = 0.008)' in text and 'solutions per' not in text
