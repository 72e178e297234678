"""Stop rules of the simulator, each on a pose built to trigger it."""

import math

import numpy as np

from mtmb_ros.sim import simulator as simmod
from mtmb_ros.sim import step_checks
from mtmb_ros.sim.scene import Wall
from mtmb_ros.sim.simulator import half_sitting_state, SimConfig, Simulator

#: The default wall of these tests (frozen: one instance serves every call).
WALL = Wall(1.0, 0.0)


def _sim(wall=WALL):
    sim = Simulator(SimConfig())
    sim.set_wall(wall)
    return sim


def test_pair_table_rules():
    t = simmod.PAIR_TABLE
    assert t[simmod.FLOOR, simmod.FOOT] == simmod.OK
    for part in (simmod.BODY, simmod.ARM, simmod.GRIPPER_R):
        assert t[simmod.FLOOR, part] == t[part, simmod.FLOOR] == simmod.FALL
    assert t[simmod.WALL, simmod.ARM] == simmod.OK
    assert t[simmod.WALL, simmod.GRIPPER_R] == simmod.GOOD_RIGHT
    assert t[simmod.WALL, simmod.GRIPPER_L] == simmod.GOOD_LEFT
    assert t[simmod.WALL, simmod.BODY] == t[simmod.WALL, simmod.FOOT] == simmod.WALL_BAD
    assert t[simmod.ARM, simmod.BODY] == t[simmod.FOOT, simmod.FOOT] == simmod.SELF


def test_body_on_the_floor_is_a_fall():
    sim = _sim()
    st = half_sitting_state(sim.desc)
    st.base_qpos[2] = 0.15
    st.base_qpos[3:7] = [math.cos(math.pi / 4), math.sin(math.pi / 4), 0, 0]   # lying on its side
    sim.load(st)
    code, _, _ = sim.contact_event()
    assert code == simmod.FALL
    assert simmod.EVENT_STATUS[code] == 'fall'


def test_torso_on_the_wall_is_forbidden_and_gripper_on_the_wall_is_good():
    sim = _sim(Wall(0.1, math.pi / 2))    # a wall through the robot's front
    sim.load(half_sitting_state(sim.desc))
    assert sim.contact_event()[0] == simmod.WALL_BAD
    sim = _sim()
    sim.load(half_sitting_state(sim.desc))
    p = sim.hand_position('right')
    sim.set_wall(Wall(-p[1] + 0.02, 0.0))  # the wall's mid-plane 2 cm beside the right gripper frame
    sim.load(half_sitting_state(sim.desc))
    code, right, left = sim.contact_event()
    assert right and not left and code == simmod.GOOD_RIGHT


def test_legs_crossing_is_a_self_collision():
    sim = simmod.Simulator(simmod.SimConfig(self_contacts=True))
    sim.set_wall(Wall(1.0, 0.0))
    st = half_sitting_state(sim.desc)
    st.base_qpos[2] = 1.5                  # in the air: no floor contact
    st.q[sim.desc.joint_names.index('leg_left_2_joint')] = -0.5    # left hip roll toward the right leg
    sim.load(st)
    code, _, _ = sim.contact_event()
    assert code == simmod.SELF
    pairs = sim.contact_names(simmod.SELF)
    assert any('leg_left' in a + b and 'leg_right' in a + b for a, b in pairs)
    # Without self-contacts (D-Reflex's DART) the same legs pass through each other...
    sim = _sim()
    sim.load(st)
    assert sim.contact_event()[0] == simmod.OK and not sim.sees_self_contacts
    # ...and a simulator that detects them sees the same bodies touch.
    sim = simmod.Simulator(simmod.SimConfig(), detect_self=True)
    sim.set_wall(Wall(1.0, 0.0))
    sim.load(st)
    assert sim.sees_self_contacts and sim.contact_event()[0] == simmod.SELF
    assert sorted(sim.contact_names(simmod.SELF)) == sorted(pairs)


def test_detected_self_contacts_are_the_physical_models_pairs_and_push_nothing():
    import numpy as np
    phys = simmod.Simulator(simmod.SimConfig(self_contacts=True))
    seen = simmod.Simulator(simmod.SimConfig(), detect_self=True)
    for sim in (phys, seen):
        sim.set_wall(Wall(5.0, 0.0))
    rng = np.random.default_rng(0)
    st = half_sitting_state(phys.desc)
    st.base_qpos[2] = 3.0                                  # in the air: robot-robot pairs only
    touching = 0
    for _ in range(40):
        st.q = rng.uniform(phys.desc.lower, phys.desc.upper)
        phys.load(st)
        seen.load(st)
        assert seen.data.ncon == 0                         # the simulated model has no robot-robot contact
        want = sorted(phys.contact_names(simmod.SELF))
        assert (phys.contact_event()[0] == simmod.SELF) == bool(want)
        assert (seen.contact_event()[0] == simmod.SELF) == bool(want)
        assert sorted(seen.contact_names(simmod.SELF)) == want
        touching += bool(want)
    assert touching > 10                                   # random joint angles often cross the limbs
    # Detection is a look, not a force: the same motion, bit for bit, with and without it.
    runs = []
    for detect in (False, True):
        sim = simmod.Simulator(simmod.SimConfig(), detect_self=detect)
        sim.set_wall(Wall(1.0, 0.0))
        st = half_sitting_state(sim.desc)
        st.q[sim.desc.joint_names.index('leg_left_2_joint')] = -0.5
        sim.load(st)
        codes = []
        for _ in range(100):
            sim.step()
            codes.append(sim.contact_event()[0])
        runs.append((sim.data.qpos.copy(), sim.data.qvel.copy(), codes))
    assert np.array_equal(runs[0][0], runs[1][0]) and np.array_equal(runs[0][1], runs[1][1])
    assert simmod.SELF in runs[1][2] and simmod.SELF not in runs[0][2]


def test_height_gap_between_robot_and_model():
    sim = _sim()
    sim.load(half_sitting_state(sim.desc))

    class Model:
        head_height = sim.head_height + 0.5
        base_height = sim.base_height
    assert simmod.height_mismatch(sim, Model()) > sim.cfg.height_gap
    Model.head_height = sim.head_height
    assert simmod.height_mismatch(sim, Model()) < 1e-12


def test_nan_state_is_detected():
    sim = _sim()
    sim.load(half_sitting_state(sim.desc))
    assert sim.finite()
    sim.data.qvel[3] = np.nan
    assert not sim.finite()


def test_skipping_far_wall_pairs_changes_nothing():
    # The robot walks its right hand into a near wall and touches it: the trajectory, contacts and events are
    # bit for bit those of MuJoCo's full check, with the far robot-wall pairs skipped or not.
    from mtmb_ros.config import load_config
    from mtmb_ros.scenario.episode import Evaluator
    from mtmb_ros.scenario.situation import Situation
    from mtmb_ros.robot.faults import FaultSet
    ev = Evaluator(load_config())
    s = Situation(0, 0, np.array([0.1, 0.0, 0.0]), np.zeros(3), Wall(0.6, 0.3), FaultSet())
    runs = []
    for skip in (True, False):
        ev.simulator(None)._filter_wall = skip
        r = ev.evaluate(s, 'right', (0.2, 1.1), max_time=5.0)
        runs.append((r.status, r.fitness, r.reached, ev.simulator(None).data.qpos.copy()))
    assert runs[0][2] and runs[0][:3] == runs[1][:3] and np.array_equal(runs[0][3], runs[1][3])
    sim = ev.simulator(None)
    assert len(sim._robot_geoms) > 20
    sim._filter_wall = True
    sim._skip_far_wall_pairs()           # the robot stands far from most of the wall: some pairs are off
    assert (sim.model.geom_contype[sim._robot_geoms] == step_checks.ROBOT_BITS_NO_WALL[0]).any()
    # Another simulator of the same cached model still knows every robot geom (whatever the bits are now).
    assert np.array_equal(Simulator(SimConfig())._robot_geoms, sim._robot_geoms)
    sim.load(sim.state())                # a load checks every pair again
    assert (sim.model.geom_contype[sim._robot_geoms] == step_checks.ROBOT_BITS[0]).all()


def test_friction_options_reach_the_compiled_model():
    import mujoco
    m = simmod.compiled_model(SimConfig(noslip_iterations=10, cone='elliptic', impratio=10.0))
    assert (m.opt.noslip_iterations, m.opt.cone, m.opt.impratio) == (10, mujoco.mjtCone.mjCONE_ELLIPTIC, 10.0)
    m = simmod.compiled_model(SimConfig(cone='pyramidal', impratio=1.0))      # MuJoCo's own defaults
    assert (m.opt.noslip_iterations, m.opt.cone, m.opt.impratio) == (0, mujoco.mjtCone.mjCONE_PYRAMIDAL, 1.0)
    m = simmod.compiled_model(SimConfig())      # the default: hard friction (doc/fidelity.md)
    assert (m.opt.noslip_iterations, m.opt.cone, m.opt.impratio) == (0, mujoco.mjtCone.mjCONE_ELLIPTIC, 10.0)


def test_friction_options_out_of_range_are_refused_by_name():
    from mtmb_ros.config import load_config
    for bad, name in (({'noslip_iterations': -1}, 'noslip_iterations'), ({'cone': 'round'}, 'cone'),
                      ({'impratio': 0.5}, 'impratio'), ({'noslip_iterations': 2.5}, 'noslip_iterations')):
        try:
            load_config(overrides={'simulation': bad})
        except ValueError as e:
            assert name in str(e)
        else:
            raise AssertionError(f'{bad} was accepted')


def test_friction_from_touch_starts_soft_hardens_on_request_and_every_load_starts_soft_again():
    import mujoco
    cfg = SimConfig(noslip_iterations=10, cone='elliptic', impratio=10.0, friction_from='touch')
    sim = Simulator(cfg)
    soft = (0, mujoco.mjtCone.mjCONE_PYRAMIDAL, 1.0)
    opts = lambda: (sim.model.opt.noslip_iterations, sim.model.opt.cone, sim.model.opt.impratio)  # noqa: E731
    assert opts() == soft
    sim.harden_friction()
    assert opts() == (10, mujoco.mjtCone.mjCONE_ELLIPTIC, 10.0)
    sim.load(sim.state())
    assert opts() == soft
    plain = Simulator(SimConfig(noslip_iterations=10))       # friction_from start: hardening changes nothing
    plain.harden_friction()
    assert plain.model.opt.noslip_iterations == 10


def test_an_episode_with_friction_from_touch_is_the_soft_one_until_the_first_touch_then_hard():
    from mtmb_ros.config import load_config
    from mtmb_ros.scenario.episode import Evaluator
    from mtmb_ros.scenario.situation import Situation
    from mtmb_ros.robot.faults import FaultSet
    s = Situation(0, 0, np.array([0.1, 0.0, 0.0]), np.zeros(3), Wall(0.6, 0.3), FaultSet())
    runs = []
    for over in ({'cone': 'pyramidal', 'impratio': 1.0}, {'friction_from': 'touch'}):
        ev = Evaluator(load_config(overrides={'simulation': over}))
        trace = []

        def watch(side, trace=trace):
            trace.append((bool(side.reached), side.sim.data.qpos.copy(), int(side.sim.model.opt.cone)))
        r = ev.evaluate(s, 'right', (0.2, 1.1), max_time=5.0, on_step=watch)
        runs.append((r, trace))
    (soft, soft_trace), (touch, touch_trace) = runs
    first = next(k for k, (reached, _, _) in enumerate(touch_trace) if reached)
    assert soft.reached['right'] == touch.reached['right']    # the same touch, at the same step
    assert first == next(k for k, (reached, _, _) in enumerate(soft_trace) if reached)
    assert all(np.array_equal(a[1], b[1]) for a, b in zip(soft_trace[:first + 1], touch_trace[:first + 1]))
    import mujoco
    assert {n for _, _, n in touch_trace[:first]} == {int(mujoco.mjtCone.mjCONE_PYRAMIDAL)}
    assert touch_trace[-1][2] == int(mujoco.mjtCone.mjCONE_ELLIPTIC)
    assert not np.array_equal(soft_trace[-1][1], touch_trace[-1][1])    # the friction differs after the touch
