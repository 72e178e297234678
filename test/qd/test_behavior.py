"""The behaviour space: reached points to cells, the default box, the cells of the box, the config's space."""

import math

import pytest

from mtmb_ros.config import load_config
from mtmb_ros.qd.behavior import BehaviorSpace
from mtmb_ros.scenario.situation import ScenarioConfig


def test_cells_are_the_squares_of_the_reached_points_hand_by_hand():
    b = BehaviorSpace()
    assert b.cells({'right': (0.19, 0.21)}, ('right',)) == (0, 1)
    assert b.cells({'right': (-0.01, 1.0), 'left': (-0.41, 0.39)}, ('right', 'left')) == (-1, 5, -3, 1)
    assert b.cells({'left': (0.5, 0.5), 'right': (0.1, 0.1)}, ('right', 'left')) == (0, 0, 2, 2)   # task order
    assert b.cells({'right': (0.1, 1.0)}, ('right', 'left')) is None            # a hand missed the wall
    assert b.cells({}, ('right',)) is None
    x, z = 0.6000000000000001, 1.0
    assert b.square(x, z) == (int(math.floor(x / 0.2)), int(math.floor(z / 0.2)))


def test_the_centre_of_a_cell_and_the_cells_of_the_box():
    b = BehaviorSpace(cell_size=0.5)
    assert b.centre(0.1, -0.1) == (0.25, -0.25)
    assert BehaviorSpace().per_hand() == 8 * 8        # X -0.75..0.75: squares -4..3; Z 0.25..1.75: 1..8
    assert BehaviorSpace().n_cells() == {'right': 64, 'both': 64 ** 2}
    with pytest.raises(ValueError, match='cell size'):
        BehaviorSpace(cell_size=0.0)


def test_the_default_box_is_the_scenario_default_and_the_config_builds_the_spaces():
    sc = ScenarioConfig()
    b = BehaviorSpace()
    assert (b.x_range, b.z_range, b.cell_size, b.f_max) == (sc.command_x, sc.command_z, sc.cell_size, sc.max_time)
    cfg = load_config(overrides={'scenario': {'command_x': [-0.5, 0.5], 'cell_size': 0.25}})
    assert cfg.behavior == BehaviorSpace((-0.5, 0.5), sc.command_z, 0.25, sc.max_time)
    assert list(cfg.commands.low) == [-0.5, sc.command_z[0]] * 2 and list(cfg.commands.high) == [0.5, 1.75] * 2
