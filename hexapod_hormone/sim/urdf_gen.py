"""Generate ``urdf/hexapod.urdf`` from the AMOSIIv2 dimensions of MODEL.md §5.

Every number of the robot body is written here once; the URDFs in ``urdf/`` are this module's
output (``hexapod.urdf``: every link; ``hexapod_merged.urdf``: fixed links folded into their parents,
what the world loads by default) and a test checks that the committed files equal it. Regenerate::

    python -m hexapod_hormone.sim.urdf_gen            # writes urdf/*.urdf of the source tree

Geometry (MODEL.md §5, §8). The base link ``trunk_rear`` has its frame at the trunk centre; the
front segment ``trunk_front`` hangs on the pitch joint ``BJ``. Each leg is a chain pointing
sideways (+y left, -y right) in its zero pose: shoulder (fixed) -> ``<LEG>_TC`` -> coxa ->
``<LEG>_CTr`` -> femur -> ``<LEG>_FTi`` -> tibia -> fixed foot sphere ``<LEG>_foot``. Joint axes
make the motor mapping's angles go straight in (s = +1 left, -1 right): TC about (0, 0, -s)
(+ = leg forward), CTr and FTi about (s, 0, 0) (+ = up). The tibia "incl. foot" length (11.5 cm)
runs from the FTi axis to the sole, so the foot sphere centre sits one foot radius short of it.
Inertias are those of the collision shapes (solid boxes, cylinders, spheres) with the given masses.
"""
import argparse
import dataclasses
import math
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..core.legs import LEGS, MAX_TORQUE, MAX_VELOCITY, LegType, joint_limits_deg, leg_type, side_sign

# -- MODEL.md §5, AMOSIIv2 at scale 1 (m, kg, deg) ---------------------------------------------
TRUNK_LENGTH, TRUNK_WIDTH, TRUNK_HEIGHT = 0.43, 0.07, 0.065
FRONT_LENGTH, FRONT_MASS = 0.12, 0.837
REAR_LENGTH, REAR_MASS = 0.31, 2.163
BACKBONE_X = 0.095                      # BJ position from the trunk centre
BACKBONE_LIMIT_DEG = 45.0
LEG_ATTACH_X = {LegType.FRONT: 0.175, LegType.MIDDLE: 0.025, LegType.HIND: -0.165}
LEG_ATTACH_Y = 0.035
LEG_ATTACH_Z = 0.0325                   # trunk top
SHOULDER = (0.045, 0.0129)              # (length, radius)
COXA = (0.035, 0.0172)
FEMUR = (0.060, 0.0129)
TIBIA_INCL_FOOT = (0.115, 0.013)
FOOT_RADIUS = 0.015
SEGMENT_MASS = 0.192                    # shoulder, coxa, femur, tibia each
FOOT_MASS = 0.040
# Colours: left legs red, right legs green (port/starboard); front segment light, rear dark.
COLOURS = {'front': (0.95, 0.75, 0.20, 1.0), 'rear': (0.25, 0.30, 0.45, 1.0),
           'L': (0.80, 0.20, 0.20, 1.0), 'R': (0.20, 0.65, 0.25, 1.0),
           'foot': (0.10, 0.10, 0.10, 1.0)}


@dataclass(frozen=True)
class _Part:
    """One rigid shape of a link: mass, centre (link frame), geometry and its orientation."""

    mass: float
    xyz: tuple
    geometry: str
    rpy: tuple
    inertia: tuple          # principal moments about the centre, in link-frame axes
    material: str


@dataclass
class _Link:
    name: str
    parts: list


@dataclass(frozen=True)
class _Joint:
    name: str
    kind: str               # 'revolute' or 'fixed'
    parent: str
    child: str
    xyz: tuple              # joint origin in the parent link frame (no rotation anywhere)
    axis: tuple = None
    limit: tuple = None     # (lower, upper, effort, velocity)


def _fmt(*values):
    return ' '.join('0' if abs(v) < 1e-12 else f'{v:.6g}' for v in values)


def _box(mass, xyz, size, material):
    lx, ly, lz = size
    inertia = (mass * (ly ** 2 + lz ** 2) / 12, mass * (lx ** 2 + lz ** 2) / 12, mass * (lx ** 2 + ly ** 2) / 12)
    return _Part(mass, xyz, f'<box size="{_fmt(*size)}"/>', (0, 0, 0), inertia, material)


def _cylinder_y(mass, s, length, radius, material, start=0.0):
    """Solid cylinder along s*y from ``start`` to ``start + length``."""
    side = mass * (3 * radius ** 2 + length ** 2) / 12
    return _Part(mass, (0, s * (start + length / 2), 0),
                 f'<cylinder radius="{radius:.6g}" length="{length:.6g}"/>', (math.pi / 2, 0, 0),
                 (side, mass * radius ** 2 / 2, side), material)


def _sphere(mass, xyz, radius, material):
    i = 2 * mass * radius ** 2 / 5
    return _Part(mass, xyz, f'<sphere radius="{radius:.6g}"/>', (0, 0, 0), (i, i, i), material)


def _limit(lo_deg, hi_deg):
    return (math.radians(lo_deg), math.radians(hi_deg), MAX_TORQUE, MAX_VELOCITY)


def _model():
    """Links and joints of the full robot (fixed shoulders and feet as links of their own)."""
    rear_centre = -TRUNK_LENGTH / 2 + REAR_LENGTH / 2
    links = [_Link('trunk_rear', [_box(REAR_MASS, (rear_centre, 0, 0),
                                       (REAR_LENGTH, TRUNK_WIDTH, TRUNK_HEIGHT), 'rear')]),
             _Link('trunk_front', [_box(FRONT_MASS, (FRONT_LENGTH / 2, 0, 0),
                                        (FRONT_LENGTH, TRUNK_WIDTH, TRUNK_HEIGHT), 'front')])]
    joints = [_Joint('BJ', 'revolute', 'trunk_rear', 'trunk_front', (BACKBONE_X, 0, 0), (0, 1, 0),
                     _limit(-BACKBONE_LIMIT_DEG, BACKBONE_LIMIT_DEG))]
    tibia_length = TIBIA_INCL_FOOT[0] - FOOT_RADIUS      # FTi axis to foot sphere centre
    for leg in LEGS:
        s, kind, colour = side_sign(leg), leg_type(leg), leg[0]
        front = kind is LegType.FRONT
        x = LEG_ATTACH_X[kind] - (BACKBONE_X if front else 0.0)
        tc_limits, ctr_limits, fti_limits = joint_limits_deg(leg)
        links += [_Link(f'{leg}_shoulder', [_cylinder_y(SEGMENT_MASS, s, *SHOULDER, colour)]),
                  _Link(f'{leg}_coxa', [_cylinder_y(SEGMENT_MASS, s, *COXA, colour)]),
                  _Link(f'{leg}_femur', [_cylinder_y(SEGMENT_MASS, s, *FEMUR, colour)]),
                  _Link(f'{leg}_tibia', [_cylinder_y(SEGMENT_MASS, s, tibia_length, TIBIA_INCL_FOOT[1], colour)]),
                  _Link(f'{leg}_foot', [_sphere(FOOT_MASS, (0, 0, 0), FOOT_RADIUS, 'foot')])]
        joints += [
            _Joint(f'{leg}_shoulder_fixed', 'fixed', 'trunk_front' if front else 'trunk_rear',
                   f'{leg}_shoulder', (x, s * LEG_ATTACH_Y, LEG_ATTACH_Z)),
            _Joint(f'{leg}_TC', 'revolute', f'{leg}_shoulder', f'{leg}_coxa', (0, s * SHOULDER[0], 0),
                   (0, 0, -s), _limit(*tc_limits)),
            _Joint(f'{leg}_CTr', 'revolute', f'{leg}_coxa', f'{leg}_femur', (0, s * COXA[0], 0),
                   (s, 0, 0), _limit(*ctr_limits)),
            _Joint(f'{leg}_FTi', 'revolute', f'{leg}_femur', f'{leg}_tibia', (0, s * FEMUR[0], 0),
                   (s, 0, 0), _limit(*fti_limits)),
            _Joint(f'{leg}_foot_fixed', 'fixed', f'{leg}_tibia', f'{leg}_foot', (0, s * tibia_length, 0)),
        ]
    return links, joints


def _merge_fixed(links, joints):
    """Fold every fixed child link into its parent (shapes moved by the joint origin)."""
    by_name = {link.name: _Link(link.name, list(link.parts)) for link in links}
    offset = {link.name: (link.name, (0.0, 0.0, 0.0)) for link in links}   # name -> (host, shift)
    kept = []
    for joint in joints:                       # parents come before children in _model()
        host, shift = offset[joint.parent]
        xyz = tuple(a + b for a, b in zip(shift, joint.xyz))
        if joint.kind == 'fixed':
            offset[joint.child] = (host, xyz)
            by_name[host].parts += [dataclasses.replace(p, xyz=tuple(a + b for a, b in zip(xyz, p.xyz)))
                                    for p in by_name.pop(joint.child).parts]
        else:
            kept.append(dataclasses.replace(joint, parent=host, xyz=xyz))
    return [by_name[link.name] for link in links if link.name in by_name], kept


def _rpy_from_matrix(r):
    """URDF rpy (R = Rz(yaw) Ry(pitch) Rx(roll)) of a rotation matrix."""
    pitch = math.asin(max(-1.0, min(1.0, -r[2, 0])))
    if abs(math.cos(pitch)) < 1e-9:
        return (math.atan2(-r[1, 2], r[1, 1]), pitch, 0.0)
    return (math.atan2(r[2, 1], r[2, 2]), pitch, math.atan2(r[1, 0], r[0, 0]))


def _inertial(parts):
    """Mass, centre, principal moments and principal-axes rpy of a set of parts (parallel axes)."""
    mass = sum(p.mass for p in parts)
    centre = sum(p.mass * np.array(p.xyz, dtype=float) for p in parts) / mass
    tensor = np.zeros((3, 3))
    for p in parts:
        d = np.array(p.xyz, dtype=float) - centre
        tensor += np.diag(p.inertia) + p.mass * (d @ d * np.eye(3) - np.outer(d, d))
    off = abs(tensor[0, 1]) + abs(tensor[0, 2]) + abs(tensor[1, 2])
    if off < 1e-12 * np.trace(tensor):
        return mass, centre, np.diag(tensor), (0.0, 0.0, 0.0)
    moments, axes = np.linalg.eigh(tensor)
    if np.linalg.det(axes) < 0:
        axes[:, 2] = -axes[:, 2]
    return mass, centre, moments, _rpy_from_matrix(axes)


def _link_xml(link):
    mass, centre, moments, rpy = _inertial(link.parts)
    text = (f'  <link name="{link.name}">\n    <inertial>\n'
            f'      <origin xyz="{_fmt(*centre)}" rpy="{_fmt(*rpy)}"/>\n      <mass value="{mass:.6g}"/>\n'
            f'      <inertia ixx="{moments[0]:.6g}" ixy="0" ixz="0" iyy="{moments[1]:.6g}" iyz="0" '
            f'izz="{moments[2]:.6g}"/>\n    </inertial>\n')
    for p in link.parts:
        origin = f'<origin xyz="{_fmt(*p.xyz)}" rpy="{_fmt(*p.rpy)}"/>'
        text += (f'    <visual>\n      {origin}\n      <geometry>{p.geometry}</geometry>\n'
                 f'      <material name="{p.material}"/>\n    </visual>\n')
        text += f'    <collision>\n      {origin}\n      <geometry>{p.geometry}</geometry>\n    </collision>\n'
    return text + '  </link>\n'


def _joint_xml(joint):
    text = (f'  <joint name="{joint.name}" type="{joint.kind}">\n    <parent link="{joint.parent}"/>\n'
            f'    <child link="{joint.child}"/>\n    <origin xyz="{_fmt(*joint.xyz)}" rpy="0 0 0"/>\n')
    if joint.axis is not None:
        text += f'    <axis xyz="{_fmt(*joint.axis)}"/>\n'
    if joint.limit is not None:
        lo, hi, effort, velocity = joint.limit
        text += (f'    <limit lower="{lo:.6f}" upper="{hi:.6f}" effort="{effort:.6g}" '
                 f'velocity="{velocity:.6g}"/>\n')
    return text + '  </joint>\n'


def generate(merged=False):
    """The URDF text of the hexapod; ``merged`` folds the fixed links into their parents.

    PyBullet's own ``URDF_MERGE_FIXED_LINKS`` (3.2.7) drops the inertial origins of the links it
    merges (the trunk's centre of mass moves 4 cm forward), so the merged variant is built here,
    with the combined inertia of all shapes. It has the same 19 joints, and each foot sphere is a
    second collision shape of its tibia link.
    """
    links, joints = _model()
    if merged:
        links, joints = _merge_fixed(links, joints)
    materials = ''.join(f'  <material name="{name}"><color rgba="{_fmt(*rgba)}"/></material>\n'
                        for name, rgba in COLOURS.items())
    variant = 'fixed links merged' if merged else 'full'
    return ''.join([
        '<?xml version="1.0"?>\n',
        f'<!-- Generated by hexapod_hormone/sim/urdf_gen.py ({variant}) from MODEL.md §5; '
        'do not edit by hand. -->\n',
        '<robot name="amosii_hexapod">\n', materials,
        *map(_link_xml, links), *map(_joint_xml, joints), '</robot>\n'])


def total_mass():
    """Total robot mass (kg) as written into the URDF."""
    return FRONT_MASS + REAR_MASS + len(LEGS) * (4 * SEGMENT_MASS + FOOT_MASS)


URDF_FILES = {'hexapod.urdf': False, 'hexapod_merged.urdf': True}   # file name -> merged


def default_output_dir():
    """``urdf/`` of the source tree."""
    return Path(__file__).resolve().parents[2] / 'urdf'


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('-o', '--output-dir', type=Path, default=default_output_dir(),
                        help='directory to write hexapod.urdf and hexapod_merged.urdf into')
    args = parser.parse_args(argv)
    args.output_dir.mkdir(parents=True, exist_ok=True)
    for name, merged in URDF_FILES.items():
        (args.output_dir / name).write_text(generate(merged))
        print(f'wrote {args.output_dir / name}')
    print(f'total mass {total_mass():.3f} kg')
    return 0


if __name__ == '__main__':
    sys.exit(main())
