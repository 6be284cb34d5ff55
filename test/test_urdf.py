"""The generated URDFs: joints, limits, masses, inertias, and that the committed files are current."""
import math

import numpy as np
import pybullet as p
import pytest

from hexapod_hormone.core.cpg import stance_posture
from hexapod_hormone.core.legs import ALL_JOINTS, BACKBONE_JOINT, LEGS, LegType, joint_names, leg_type, side_sign
from hexapod_hormone.core.paths import share_file
from hexapod_hormone.sim import urdf_gen

VARIANTS = {'hexapod.urdf': (False, 31), 'hexapod_merged.urdf': (True, 19)}   # merged, joints in PyBullet


@pytest.fixture(scope='module')
def client():
    cid = p.connect(p.DIRECT)
    yield cid
    p.disconnect(cid)


def _load(client, name):
    return p.loadURDF(str(share_file('urdf', name)), flags=p.URDF_USE_INERTIA_FROM_FILE, physicsClientId=client)


def _joints(client, robot):
    infos = [p.getJointInfo(robot, i, physicsClientId=client)
             for i in range(p.getNumJoints(robot, physicsClientId=client))]
    return {i[1].decode(): i for i in infos if i[2] != p.JOINT_FIXED}, infos


@pytest.mark.parametrize('name', VARIANTS)
def test_committed_urdf_equals_generator_output(name):
    assert share_file('urdf', name).read_text() == urdf_gen.generate(merged=VARIANTS[name][0])


@pytest.mark.parametrize('name', VARIANTS)
def test_urdf_loads_quietly_with_19_named_joints(client, name, capfd):
    robot = _load(client, name)
    out, err = capfd.readouterr()
    assert 'warning' not in (out + err).lower() and 'error' not in (out + err).lower()
    movable, infos = _joints(client, robot)
    assert len(infos) == VARIANTS[name][1]
    assert len(movable) == 19 and set(movable) == set(ALL_JOINTS)


def _axis_in_link_frame(client, robot, info):
    """PyBullet reports a joint axis in the child's inertial frame; rotate it into the URDF link frame."""
    orn = p.getDynamicsInfo(robot, info[0], physicsClientId=client)[4]
    return np.array(p.getMatrixFromQuaternion(orn)).reshape(3, 3) @ np.array(info[13])


@pytest.mark.parametrize('name', VARIANTS)
def test_joint_limits_effort_velocity_and_axes(client, name):
    robot = _load(client, name)
    movable, _ = _joints(client, robot)
    tc_limit = {LegType.FRONT: 70, LegType.MIDDLE: 60, LegType.HIND: 70}
    for leg in LEGS:
        s = side_sign(leg)
        tc, ctr, fti = (movable[n] for n in joint_names(leg))
        expected = [(tc, -tc_limit[leg_type(leg)], tc_limit[leg_type(leg)], (0, 0, -s)),
                    (ctr, -75, 75, (s, 0, 0)), (fti, -130, -20, (s, 0, 0))]
        for info, lo, hi, axis in expected:
            assert math.degrees(info[8]) == pytest.approx(lo, abs=1e-3)
            assert math.degrees(info[9]) == pytest.approx(hi, abs=1e-3)
            assert _axis_in_link_frame(client, robot, info) == pytest.approx(axis, abs=1e-6)
    bj = movable[BACKBONE_JOINT]
    assert (math.degrees(bj[8]), math.degrees(bj[9])) == pytest.approx((-45, 45), abs=1e-3)
    assert _axis_in_link_frame(client, robot, bj) == pytest.approx((0, 1, 0), abs=1e-6)
    for info in movable.values():
        assert info[10] == pytest.approx(26.75) and info[11] == pytest.approx(10.47)


@pytest.mark.parametrize('name', VARIANTS)
def test_total_mass_is_7_85_kg(client, name):
    robot = _load(client, name)
    masses = [p.getDynamicsInfo(robot, i, physicsClientId=client)[0]
              for i in range(-1, p.getNumJoints(robot, physicsClientId=client))]
    assert sum(masses) == pytest.approx(7.85, abs=0.1)
    assert sum(masses) == pytest.approx(urdf_gen.total_mass(), abs=1e-6)
    assert min(masses) > 0


def _whole_body_com(client, robot):
    n = p.getNumJoints(robot, physicsClientId=client)
    total, weighted = 0.0, np.zeros(3)
    base = p.getBasePositionAndOrientation(robot, physicsClientId=client)[0]
    for i in range(-1, n):
        m = p.getDynamicsInfo(robot, i, physicsClientId=client)[0]
        pos = base if i < 0 else p.getLinkState(robot, i, physicsClientId=client)[0]
        total += m
        weighted += m * np.array(pos)
    return weighted / total


def test_merged_urdf_keeps_the_mass_distribution(client):
    """Our merge (unlike PyBullet's URDF_MERGE_FIXED_LINKS) keeps every centre of mass in place."""
    full = _whole_body_com(client, _load(client, 'hexapod.urdf'))
    merged = _whole_body_com(client, _load(client, 'hexapod_merged.urdf'))
    assert merged == pytest.approx(full, abs=1e-6)


@pytest.mark.parametrize('name', VARIANTS)
def test_inertias_are_physical(client, name):
    robot = _load(client, name)
    for i in range(-1, p.getNumJoints(robot, physicsClientId=client)):
        a, b, c = p.getDynamicsInfo(robot, i, physicsClientId=client)[2]
        assert min(a, b, c) > 0
        assert a + b >= c and b + c >= a and a + c >= b


def test_stance_posture_puts_soles_about_4_cm_below_the_trunk_centre():
    """Planar leg geometry (MODEL.md §5 sanity figure: trunk centre 3.7-4.6 cm above the ground)."""
    _, ctr, fti = stance_posture('L2')
    femur, tibia = urdf_gen.FEMUR[0], urdf_gen.TIBIA_INCL_FOOT[0] - urdf_gen.FOOT_RADIUS
    sole = urdf_gen.LEG_ATTACH_Z + femur * math.sin(ctr) + tibia * math.sin(ctr + fti) - urdf_gen.FOOT_RADIUS
    assert -sole == pytest.approx(0.0386, abs=5e-4)
