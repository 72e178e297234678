"""Wall geometry and its placement in the simulation."""

import numpy as np
import pytest

from mtmb_ros.sim.scene import Wall
from mtmb_ros.sim.simulator import half_sitting_state, SimConfig, Simulator


def test_wall_coordinates_round_trip():
    w = Wall(0.7, 0.4)
    for x, z in [(0.0, 1.0), (-0.5, 0.3), (0.7, 1.7)]:
        p = w.to_world(x, z, 0.07)
        assert np.allclose(w.to_wall(p), [x, z])
        assert np.isclose(w.distance_to_face(p), 0.07 - 0.025)
    # a = 0 puts the wall on the robot's right, its face looking at +y.
    assert np.allclose(Wall(0.6, 0.0).center, [0, -0.6, 1.1])
    assert np.allclose(Wall(0.6, 0.0).normal, [0, 1, 0])


@pytest.mark.parametrize('args', [(0.01, 0.0), (float('nan'), 0.0), (0.5, float('inf'))])
def test_impossible_walls_raise(args):
    with pytest.raises(ValueError):
        Wall(*args)


def test_simulator_places_and_turns_the_wall():
    sim = Simulator(SimConfig())
    w = Wall(0.8, -0.6)
    sim.set_wall(w)
    sim.load(half_sitting_state(sim.desc))
    gid = sim.model.geom('wall').id
    assert np.allclose(sim.data.geom_xpos[gid], w.center)
    # The box's thin axis (local y) is the wall normal, its long axis (local x) the wall tangent.
    R = sim.data.geom_xmat[gid].reshape(3, 3)
    assert np.allclose(R[:, 0], w.tangent) and np.allclose(np.abs(R[:, 1] @ w.normal), 1.0)
