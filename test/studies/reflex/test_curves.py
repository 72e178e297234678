"""The learning curve's training episodes: what a row costs, and the nested prefixes at a share or a budget."""

import numpy as np

from mtmb_ros.experiment.runner import REUSED
from mtmb_ros.reflex import candidates as cand
from mtmb_ros.reflex import data
from mtmb_ros.studies.reflex import curves


def log_row(situation, worker=0, status='ok', hands='right'):
    return {'situation': situation, 'hands': hands, 'command': [0.1, 0.9] if hands == 'right' else [0.1, 0.9] * 2,
            'fitness': 10.0, 'cells': [1, 2], 'status': status, 'worker': worker}


def archive_set():
    """Seed 7: situation 0, 3 rows (1 reused); situation 1, 2 rows and a lost worker's; situation 2 no features."""
    rows = [log_row(0), log_row(0, worker=REUSED), log_row(0, hands='both'),
            log_row(1), log_row(1, status='worker_timeout'), log_row(1, worker=1), log_row(2)]
    return data.from_log_rows(rows, lambda k: None if k[1] == 2 else np.array([float(k[1])]), 7, ['a'], 10.0,
                              'analytic')


def grid_set(seed=9, n=2):
    x, z = (-0.75, 0.75), (0.25, 1.75)
    grids = {'right': cand.right_grid(x, z, 2), 'both': cand.both_grid(x, z, 2)}
    recs = [{'seed': seed, 'situation': i, 'features': [0.5], 'right': [False] * 4, 'both': [True] * 16}
            for i in range(n)]
    return data.from_grid_records(recs, grids, ['a'], 'analytic')


def test_a_reused_row_costs_no_episode_and_a_lost_worker_one():
    ts = archive_set()
    # Situation 0: 3 rows, one reused; situation 1: 3 log rows (the lost worker's row is no training row, but
    # its episode was run); situation 2 has no features: no row, and no cost counted.
    assert ts.groups == [(7, 0), (7, 1)] and len(ts) == 5
    assert ts.episodes == {(7, 0): 2, (7, 1): 3} and ts.episode_count() == 5
    assert data.log_episodes([log_row(4, worker=REUSED)], 3) == {(3, 4): 0}


def test_grid_contacts_count_one_episode_each_and_sets_add_up():
    g = grid_set()
    assert g.episodes == {(9, 0): 20, (9, 1): 20}
    both = data.merge([archive_set(), g, grid_set(n=1)])       # situation (9, 0) twice: its episodes add up
    assert both.episodes == {(7, 0): 2, (7, 1): 3, (9, 0): 40, (9, 1): 20} and both.episode_count() == 65
    sub = both.subset([0, 3])
    assert sub.episodes == {(7, 0): 2, (9, 1): 20} and sub.episode_count() == 22


def test_share_points_are_the_former_curve_sizes_with_their_episodes():
    ts = data.merge([archive_set(), grid_set()])
    eps = curves.group_episodes(ts, ts.situations())
    assert eps == [2, 3, 20, 20]
    points, below = curves.curve_points(ts, ts.situations(), 2)
    assert points == [{'train_situations': 2, 'train_episodes': 5}, {'train_situations': 4, 'train_episodes': 45}]
    assert below == []
    assert [p['train_situations'] for p in curves.share_points([1] * 6, 4)] == [2, 3, 4, 6]    # round(6 k / 4)
    assert curves.share_points([1, 1, 1], 5) == [{'train_situations': n, 'train_episodes': n} for n in (1, 2, 3)]


def test_a_budget_takes_the_longest_prefix_within_it():
    points, below = curves.budget_points([2, 3, 20, 20], [25, 5, 4, 44, 45])
    assert below == []
    assert [(p['budget'], p['train_situations'], p['train_episodes']) for p in points] == [
        (4, 1, 2), (5, 2, 5), (25, 3, 25), (44, 3, 25), (45, 4, 45)]
    assert all(p['budget_reached'] for p in points)
    # Situations that cost nothing (all reused) join the prefix they follow.
    assert curves.budget_points([2, 0, 3], [2])[0] == [
        {'train_situations': 2, 'train_episodes': 2, 'budget': 2, 'budget_reached': True}]


def test_a_budget_over_the_data_is_flagged_and_one_under_a_situation_has_no_point():
    ts = data.merge([archive_set(), grid_set()])
    points, below = curves.curve_points(ts, ts.situations(), 4, [1, 46, 1000, 46])
    assert below == [1]
    assert points == [{'train_situations': 4, 'train_episodes': 45, 'budget': 46, 'budget_reached': False},
                      {'train_situations': 4, 'train_episodes': 45, 'budget': 1000, 'budget_reached': False}]


def test_interleave_takes_the_kinds_in_turns_until_each_is_used_up():
    from mtmb_ros.studies.reflex.curves import interleave
    assert interleave([[4, 5, 6], [0, 1]]) == [4, 0, 5, 1, 6]
    assert interleave([[], [2, 3]]) == [2, 3] and interleave([]) == []


def test_the_log_fit_gains_its_slope_per_doubling_and_reaches_the_goal_where_the_line_does():
    fit = curves.log_fit([1000, 2000, 4000, 8000], [50.0, 55.0, 60.0, 65.0], 75.0)
    assert fit == {'points_per_doubling': 5.0, 'goal_pct': 75.0, 'size_at_goal': 32000}
    assert curves.log_fit([1000, 2000, 4000], [60.0, 55.0, 50.0], 75.0)['size_at_goal'] is None
    assert curves.log_fit([1000, 1000, 2000], [50.0, 51.0, 52.0], 75.0) is None     # two sizes: no line
