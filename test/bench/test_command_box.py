"""bench/command_box.py: the box rule on known points, cell edges, and the seeded commands (the probe is the bench)."""

from bench_scripts import load
import numpy as np
import pytest


def _bench():
    return load('command_box')


def test_edges_move_out_to_cell_multiples_and_a_multiple_stays():
    b = _bench()
    assert b.edge_out(0.25, 0.2, False) == pytest.approx(0.2) and b.edge_out(1.75, 0.2, True) == pytest.approx(1.8)
    assert b.edge_out(-0.75, 0.2, False) == pytest.approx(-0.8) and b.edge_out(0.4, 0.2, True) == pytest.approx(0.4)


def test_the_box_holds_the_share_asked_and_widens_where_the_points_lie_beyond():
    b = _bench()
    rng = np.random.default_rng(0)
    pts = np.column_stack([rng.uniform(-0.9, 0.7, 1000), rng.uniform(0.3, 1.9, 1000)])
    box, share = b.choose_box(pts, 0.005, 0.99, 0.2, ((-1.5, 1.5), (0.0, 2.2)))
    assert box == ((-1.0, 0.8), (0.2, 2.0)) and share == 1.0
    # 3% of the points far above: the quantile edge leaves them out, so the top edge climbs to hold 99%
    pts2 = np.vstack([pts, np.column_stack([rng.uniform(-0.5, 0.5, 30), rng.uniform(2.0, 2.1, 30)])])
    box2, share2 = b.choose_box(pts2, 0.005, 0.99, 0.2, ((-1.5, 1.5), (0.0, 2.2)))
    assert box2[0] == box[0] and box2[1][0] == 0.2 and box2[1][1] > 2.0 and share2 >= 0.99
    with pytest.raises(RuntimeError):      # the points reach the probe's own limits
        b.choose_box(pts2, 0.005, 0.99, 0.2, ((-1.5, 1.5), (0.0, 2.0)))


def test_commands_are_seeded_per_task_uniform_over_the_probe_box():
    b = _bench()
    box = ((-1.5, 1.5), (0.0, 2.2))
    c = b.commands(3, 'both', 500, box, 0)
    assert c == b.commands(3, 'both', 500, box, 0) and c != b.commands(4, 'both', 500, box, 0)
    a = np.array(c)
    assert a.shape == (500, 4) and (a[:, ::2] >= -1.5).all() and (a[:, ::2] <= 1.5).all()
    assert (a[:, 1::2] >= 0).all() and (a[:, 1::2] <= 2.2).all() and a[:, 0].min() < -1.4 and a[:, 1].max() > 2.1
    assert np.array(b.commands(3, 'right', 5, box, 0)).shape == (5, 2)
