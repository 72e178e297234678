"""The situation features: which names are Talos's, and which Talos situations no robot can be in."""

import numpy as np
import pytest

from mtmb_ros.reflex import features as feat


JOINTS = ('leg_left_1_joint', 'arm_right_4_joint')


def test_talos_names_give_back_their_joints_and_other_names_none():
    names = feat.talos_names(JOINTS)
    assert feat.talos_joints(names) == JOINTS
    assert feat.talos_joints(feat.ANALYTIC_NAMES) is None
    assert feat.talos_joints(list(feat.BASE_NAMES) + list(feat.WALL_NAMES)) is None      # no posture
    assert feat.talos_joints(['x:leg'] + names[1:]) is None                             # not a joint name


def test_check_talos_refuses_a_zero_quaternion_and_a_wall_inside_the_robot():
    names = feat.talos_names(JOINTS)
    good = feat.talos_features([0.1, -0.2], [0, 0, 1.0, 1, 0, 0, 0], 0.6, 0.2)
    assert feat.check_talos(good, names) is good
    with pytest.raises(ValueError, match='zero'):
        feat.check_talos(feat.talos_features([0, 0], [0, 0, 1.0, 0, 0, 0, 0], 0.6, 0.2), names)
    with pytest.raises(ValueError, match='wall_distance'):
        feat.check_talos(feat.talos_features([0, 0], [0, 0, 1.0, 1, 0, 0, 0], 0.0, 0.2), names)
    analytic = np.zeros(len(feat.ANALYTIC_NAMES))
    assert feat.check_talos(analytic, feat.ANALYTIC_NAMES) is analytic                 # not Talos: not checked
