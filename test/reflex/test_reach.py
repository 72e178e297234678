"""The reach views: the hands' wall positions from the posture features, and the classifier inputs."""

import numpy as np
import pytest

from mtmb_ros.reflex import features as feat, reach, views


@pytest.fixture(scope='module')
def talos():
    from mtmb_ros.config import load_config
    from mtmb_ros.scenario.episode import Evaluator
    from mtmb_ros.sim import simulator as simmod
    ev = Evaluator(load_config())
    ev.ctl.reset(ev.q_start)
    return ev, simmod, simmod.pin_to_robot_state(ev.ctl, 0.0)


def test_the_hands_wall_positions_are_where_the_simulator_puts_the_hands(talos):
    from mtmb_ros.sim.scene import Wall
    ev, simmod, start = talos
    desc = ev.desc
    names = feat.talos_names(desc.joint_names)
    sim = ev.simulator(None)
    rng = np.random.default_rng(3)
    for k in range(5):
        q = np.clip(start.q + rng.normal(0, 0.3, start.q.shape), desc.lower, desc.upper)
        base = start.base_qpos.copy()
        base[:3] += rng.normal(0, 0.1, 3)
        quat = base[3:] + rng.normal(0, 0.1, 4)
        base[3:] = quat / np.linalg.norm(quat)
        wall = Wall(float(rng.uniform(0.4, 1.0)), float(rng.uniform(-1, 1)))
        sim.set_wall(wall)
        sim.load(simmod.RobotState(4.0, base, np.zeros(6), q, np.zeros_like(q)))
        expected = np.concatenate([wall.to_wall(sim.hand_position(h)) for h in ('right', 'left')])
        x = feat.talos_features(q, base, wall.distance, wall.angle)
        assert np.allclose(reach.hands_on_wall(x, names), expected, atol=1e-6), k


def test_views_build_the_inputs_they_say(talos):
    ev, _, start = talos
    names = feat.talos_names(ev.desc.joint_names)
    x = feat.talos_features(start.q, start.base_qpos, 0.7, 0.3)
    hw = reach.hands_on_wall(x, names)
    right = np.array([[0.1, 1.0], [-0.3, 0.5]])
    both = np.array([[0.1, 1.0, -0.2, 1.2]])
    assert views.available(names) == list(views.VIEWS)
    assert np.array_equal(views.inputs('situation', x, right, names), np.hstack([np.tile(x, (2, 1)), right]))
    assert np.array_equal(views.inputs('command', x, right, names), right)
    assert np.allclose(views.inputs('reach', x, right, names), np.hstack([right, right - hw[:2]]))
    assert np.allclose(views.inputs('reach', x, both, names), np.hstack([both, both - hw]))
    assert np.allclose(views.inputs('reach_wall', x, right, names),
                       np.hstack([right, right - hw[:2], np.tile([0.7, 0.3], (2, 1))]))
    # Rows of several situations, with and without the hands' positions given, agree.
    x2 = feat.talos_features(start.q, start.base_qpos, 0.5, -0.4)
    rows = np.vstack([x, x2])
    hw2 = np.vstack([hw, reach.hands_on_wall(x2, names)])
    assert np.allclose(views.inputs('reach', rows, right, names), views.inputs('reach', rows, right, names, hw2))
    assert views.available(feat.ANALYTIC_NAMES) == ['situation', 'command']
    with pytest.raises(ValueError, match='Talos situation features'):
        reach.hands_on_wall(np.zeros(6), feat.ANALYTIC_NAMES)
    with pytest.raises(ValueError, match='unknown view'):
        views.inputs('elbows', x, right, names)
    with pytest.raises(ValueError, match='2 \\(right hand\\) or 4'):
        views.inputs('command', x, np.zeros((1, 3)), names)
