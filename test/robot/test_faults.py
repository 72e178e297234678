"""Faults: validation, D-Reflex's sampler, and their effect on the simulated robot."""

import numpy as np
import pytest

from mtmb_ros.robot.faults import AMPUTATED, Fault, FaultSet, LOCKED, PASSIVE, sample_faults
from mtmb_ros.robot.model import RIGHT_LEG_JOINTS
from mtmb_ros.sim.simulator import half_sitting_state, SimConfig, Simulator


def test_validation_errors_are_clear():
    with pytest.raises(ValueError, match='unknown joint'):
        FaultSet.from_pairs([('leg_left_4_joint', PASSIVE)])
    with pytest.raises(ValueError, match='unknown fault kind'):
        FaultSet.from_pairs([('leg_right_4_joint', 'broken')])
    with pytest.raises(ValueError, match='twice'):
        FaultSet.from_pairs([('leg_right_4_joint', PASSIVE), ('leg_right_4_joint', LOCKED)])
    with pytest.raises(ValueError, match='below the amputated'):
        FaultSet.from_pairs([('leg_right_3_joint', AMPUTATED), ('leg_right_5_joint', LOCKED)])


def test_fault_set_is_ordered_and_hashable():
    a = FaultSet.from_pairs([('leg_right_5_joint', LOCKED), ('leg_right_2_joint', PASSIVE)])
    b = FaultSet.from_pairs([('leg_right_2_joint', PASSIVE), ('leg_right_5_joint', LOCKED)])
    assert a == b and hash(a) == hash(b)
    assert a.faults[0].joint == 'leg_right_2_joint'


def test_sampler_follows_d_reflex_distribution():
    rng = np.random.default_rng(0)
    draws = [sample_faults(rng) for _ in range(4000)]
    assert all(len(d.faults) > 0 for d in draws)
    first = [d.faults[0] for d in draws]
    # The hip yaw is damaged with p = 0.5 / (1 - 2^-6) given that a draw is never empty.
    p1 = np.mean([f.joint == RIGHT_LEG_JOINTS[0] for f in first])
    assert abs(p1 - 0.5 / (1 - 0.5 ** 6)) < 0.03
    kinds = [f.kind for d in draws for f in d.faults]
    share = {k: kinds.count(k) / len(kinds) for k in (AMPUTATED, PASSIVE, LOCKED)}
    assert abs(share[AMPUTATED] - 0.25) < 0.03 and abs(share[PASSIVE] - 0.375) < 0.03
    for d in draws:   # an amputation ends the chain
        if d.amputated:
            assert d.faults[-1].kind == AMPUTATED


def test_amputated_bodies_are_absent():
    sim = Simulator(SimConfig(), FaultSet((Fault('leg_right_4_joint', AMPUTATED),)))
    names = {sim.model.body(i).name for i in range(sim.model.nbody)}
    assert 'leg_right_3_link' in names
    assert not names & {'leg_right_4_link', 'leg_right_5_link', 'leg_right_6_link', 'right_sole_link'}
    assert sim.model.nu == 29 and sim.model.nq == 36
    sim.load(half_sitting_state(sim.desc))     # joints missing from the model are skipped
    assert np.isnan(sim.state().q[sim.desc.joint_names.index('leg_right_5_joint')])


def test_passive_joint_gets_no_torque_and_locked_joint_does_not_move():
    fs = FaultSet((Fault('leg_right_4_joint', PASSIVE), Fault('leg_right_2_joint', LOCKED)))
    sim = Simulator(SimConfig(), fs)
    st = half_sitting_state(sim.desc)
    sim.load(st)
    names = list(sim.desc.joint_names)
    i_pass, i_lock = names.index('leg_right_4_joint'), names.index('leg_right_2_joint')
    target = st.q.copy()
    target[i_lock] += 0.3      # the servo of a locked joint is off: a target change must not move it
    target[i_pass] += 0.3
    sim.set_targets(target)
    q_lock0 = sim.state().q[i_lock]
    forces = []
    for _ in range(200):
        sim.step()
        forces.append(sim.data.actuator_force[sim.model.actuator('leg_right_4_joint').id])
    assert np.all(np.asarray(forces) == 0.0)
    assert abs(sim.state().q[i_lock] - q_lock0) < 2e-3
