"""D-Reflex's set-up options: reflex contact, momentum task, start posture, no self-contacts, pre-fault rules."""

import numpy as np
import pinocchio as pin
import pytest

from mtmb_ros.config import load_config
from mtmb_ros.experiment.situations import sample_situation
from mtmb_ros.robot.model import INRIA_START, load_description, start_pin
from mtmb_ros.scenario.episode import Evaluator
from mtmb_ros.scenario.lockstep import ControllerSide, Observation
from mtmb_ros.sim import simulator as simmod

DREFLEX = {'controller': {'hand_contact': 'reflex', 'momentum_weight': 1000.0, 'torso_weight': 0.0,
                          'left_arm_posture_scale': 1.0},
           'simulation': {'kv': 50.0, 'self_contacts': False},
           'scenario': {'posture_time': 4.0, 'start_posture': 'inria_start', 'stop_rules': 'none'}}


@pytest.fixture(scope='module')
def dr():
    return Evaluator(load_config(overrides=DREFLEX))


@pytest.fixture(scope='module')
def dr_situation(dr):
    return sample_situation(3, 0, dr)


def test_inria_start_has_its_joint_angles_and_flat_soles_on_the_floor(dr):
    m, d = dr.ctl.model, dr.ctl.model.createData()
    q = start_pin(m, dr.desc, 'inria_start')
    for joint, v in INRIA_START.items():
        assert q[m.joints[m.getJointId(joint)].idx_q] == v
    pin.framesForwardKinematics(m, d, q)
    for f in ('left_sole_link', 'right_sole_link'):
        M = d.oMf[m.getFrameId(f)]
        assert abs(M.translation[2]) < 1e-3 and np.allclose(M.rotation, np.eye(3), atol=1e-3)
    with pytest.raises(ValueError, match='start posture'):
        start_pin(m, dr.desc, 'crouch')


def test_reflex_contact_starts_at_the_target_and_moves_to_the_touch(dr, dr_situation, monkeypatch):
    side = ControllerSide(dr)
    side.start(dr_situation, 'right', (0.0, 1.0))
    ctl = dr.ctl
    side.compute_ahead(Observation(0, False, False))
    assert not ctl.in_contact('right')
    side.compute_ahead(Observation(1, False, False))
    assert ctl.in_contact('right') and not ctl.in_contact('left')
    assert np.allclose(ctl.hands[0].contact_ref, side.targets['right'])
    # The model believes in a push of at least hand_fmin (30 N) before the hand touches anything, to OSQP's
    # tolerance (relative 1e-3 of the largest constraint row: the dynamics rows, hundreds of N).
    nv = ctl.nv
    assert ctl.solution[nv + 24 + 2] > ctl.cfg.hand_fmin - 0.5
    before, _ = ctl._model_hand_pose(0)
    side.compute_ahead(Observation(2, True, False))      # the first touch: the reference moves there
    assert np.allclose(ctl.hands[0].contact_ref, before)
    assert np.linalg.norm(before - side.targets['right']) > 0.05


@pytest.mark.parametrize('hands,command', [('right', (0.0, 1.0)), ('both', (0.3, 1.0, -0.3, 1.0))])
def test_reflex_contacts_computed_ahead_give_the_step_by_step_result(dr, dr_situation, hands, command):
    a = dr.evaluate(dr_situation, hands, command).to_dict()
    b = dr.evaluate(dr_situation, hands, command, lookahead=16).to_dict()
    a.pop('wall_time')
    b.pop('wall_time')
    assert a == b
    assert a['reached']        # a touch happened, so a rollback and a contact move were exercised


def test_momentum_rows_are_the_weighted_angular_centroidal_map(dr):
    ctl = dr.ctl
    assert ctl.n_mom == 2
    ctl.reset(dr.q_start)
    ctl.v[:] = np.random.default_rng(0).normal(scale=0.1, size=ctl.nv)
    ctl._build()
    d = ctl.model.createData()
    pin.computeCentroidalMapTimeVariation(ctl.model, d, ctl.q, ctl.v)
    w = np.sqrt(ctl.cfg.momentum_weight)
    rows = ctl.qp.task_rows['momentum']
    assert np.allclose(ctl.qp.task_J[rows], w * d.Ag[3:5])
    L = d.Ag[3:5] @ ctl.v
    assert np.allclose(ctl.qp.task_r[rows], w * (-ctl.cfg.momentum_kp * L - d.dAg[3:5] @ ctl.v))


def test_without_self_contacts_robot_geoms_never_collide_with_each_other(dr):
    m = dr.simulator(None).model
    robot = [g for g in range(m.ngeom) if m.geom(g).name not in ('floor', 'wall')]
    ct, ca = m.geom_contype[robot], m.geom_conaffinity[robot]
    assert not ((ct[:, None] & ca[None, :]) | (ca[:, None] & ct[None, :])).any()
    floor = m.geom('floor').id
    assert ((ct & m.geom_conaffinity[floor]) | (ca & m.geom_contype[floor])).all()


def test_prefault_self_collision_rejects_only_under_its_rule():
    desc = load_description()
    half_sitting = {'start_posture': 'half_sitting', 'posture_time': 3.0}
    evs = {r: Evaluator(load_config(overrides={'scenario': dict(half_sitting, stop_rules=r)}))
           for r in ('none', 'model_spheres')}
    # Situation 1 of seed 0 (first draw) from half-sitting: its pre-fault posture overlaps the model's spheres.
    s = sample_situation(1, 0, evs['none'])
    assert s.draws == 1 and 'model_spheres' in s.prefault
    assert evs['model_spheres'].prepare(s) == s.prefault['model_spheres']
    assert desc.n_joints == 32
    assert simmod.SELF > simmod.GOOD_LEFT       # a self-contact outranks a good hand contact in contact_event
