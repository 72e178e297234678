"""The controller model's sphere check (inria_wbc's members and spheres)."""

import numpy as np
import pytest

from mtmb_ros.robot.model import load_description
from mtmb_ros.robot.spheres import load_spheres, MEMBERS, ModelSpheres


@pytest.fixture(scope='module')
def spheres():
    return ModelSpheres(load_description())


def test_file_has_five_members_and_radii_are_half_the_listed_diameters():
    s = load_spheres()
    assert {x.member for x in s} == set(MEMBERS) and len(s) == 116
    torso = [x for x in s if x.link == 'torso_2_link']
    assert len(torso) == 18 and torso[0].radius == pytest.approx(0.1)


def test_half_sitting_is_clear_and_crossing_an_arm_into_the_torso_collides(spheres):
    desc = load_description()
    assert spheres.first_collision(desc.half_sitting) is None
    q = desc.half_sitting.copy()
    q[desc.joint_names.index('arm_left_1_joint')] = -1.2      # left arm swung across the chest
    a, b = spheres.first_collision(q)
    assert {a.member, b.member} == {'arm_left', 'torso'}


def test_check_matches_brute_force_distances(spheres):
    desc = load_description()
    rng = np.random.default_rng(1)
    found = 0
    for _ in range(50):
        q = rng.uniform(desc.lower, desc.upper)
        c = spheres.centres(q).copy()
        hits = [(i, j) for i in range(len(c)) for j in range(i + 1, len(c))
                if spheres.spheres[i].member != spheres.spheres[j].member
                and np.linalg.norm(c[i] - c[j]) < spheres.spheres[i].radius + spheres.spheres[j].radius]
        pair = spheres.first_collision(q)
        assert (pair is None) == (not hits)
        if hits:
            found += 1
            i, j = hits[0]
            assert pair == (spheres.spheres[i], spheres.spheres[j])
    assert found > 0


def test_spheres_ride_on_the_parent_joint_frame_as_in_inria_wbc(spheres):
    # The gripper's spheres are in the arm_*_7 joint frame (the gripper base link hangs on it by a fixed joint).
    desc = load_description()
    c = spheres.centres(desc.half_sitting)
    m, d = spheres.model, spheres.data
    k = next(i for i, s in enumerate(spheres.spheres) if s.link == 'gripper_right_base_link' and s.index == 0)
    arm7 = m.body('arm_right_7_link').id
    expected = d.xpos[arm7] + d.xmat[arm7].reshape(3, 3) @ np.array([0, 0, -0.1])
    assert np.allclose(c[k], expected)


def test_arm_check_is_the_brute_force_check_of_the_two_arms(spheres):
    # The arm_spheres rule: the first overlapping pair between the left arm and the right arm (grippers included).
    desc = load_description()
    rng = np.random.default_rng(2)
    folded = desc.half_sitting.copy()                         # both arms swung across the chest, elbows bent
    for name, v in (('arm_left_1', -1.2), ('arm_right_1', 1.2), ('arm_left_2', 0.0), ('arm_right_2', 0.0),
                    ('arm_left_4', -1.0), ('arm_right_4', -1.0)):
        folded[desc.joint_names.index(f'{name}_joint')] = v
    poses = [folded] + [folded + rng.normal(0.0, 0.2, len(folded)) for _ in range(40)]
    poses += [rng.uniform(desc.lower, desc.upper) for _ in range(100)]
    found = crossed = 0
    for q in poses:
        c = spheres.centres(q).copy()
        arms = [(i, j) for i in range(len(c)) for j in range(i + 1, len(c))
                if {spheres.spheres[i].member, spheres.spheres[j].member} == {'arm_left', 'arm_right'}
                and np.linalg.norm(c[i] - c[j]) < spheres.spheres[i].radius + spheres.spheres[j].radius]
        anything, pair = spheres.collisions(q)
        assert (pair is None) == (not arms) and spheres.first_arm_collision(q) == pair
        assert anything == spheres.first_collision(q)
        found += anything is not None
        if arms:
            crossed += 1
            i, j = arms[0]
            assert pair == (spheres.spheres[i], spheres.spheres[j]) and anything is not None
    assert crossed > 0 and found > crossed           # some poses collide with no arm pair
