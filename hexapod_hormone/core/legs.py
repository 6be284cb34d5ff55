"""Leg names, joint names, sides and attachment points of the AMOSII-like hexapod (MODEL.md §5).

The order ``L1 L2 L3 R1 R2 R3`` (1 front, 2 middle, 3 hind) is used for every array, topic and
CSV column in the package; this module is the only place that spells it out.
"""
from enum import Enum

LEGS = ('L1', 'L2', 'L3', 'R1', 'R2', 'R3')
LEG_JOINTS = ('TC', 'CTr', 'FTi')
BACKBONE_JOINT = 'BJ'
NUM_LEGS = len(LEGS)


class LegType(Enum):
    """Position of a leg along the body; selects its motor mapping (MODEL.md §3)."""

    FRONT = 1
    MIDDLE = 2
    HIND = 3


def check_leg(leg):
    """Return ``leg`` if it is a known leg name, else raise ``ValueError`` naming the choices."""
    if leg not in LEGS:
        raise ValueError(f'unknown leg {leg!r}; expected one of {", ".join(LEGS)}')
    return leg


def leg_index(leg):
    """Index of ``leg`` in :data:`LEGS`."""
    return LEGS.index(check_leg(leg))


def leg_type(leg):
    """Front, middle or hind, from the digit of the leg name."""
    return LegType(int(check_leg(leg)[1]))


def side_sign(leg):
    """+1 for left legs, -1 for right legs (the ``s`` of MODEL.md §8's joint axes)."""
    return 1 if check_leg(leg)[0] == 'L' else -1


def joint_names(leg):
    """The three joint names of ``leg``: ``<LEG>_TC``, ``<LEG>_CTr``, ``<LEG>_FTi``."""
    check_leg(leg)
    return tuple(f'{leg}_{j}' for j in LEG_JOINTS)


ALL_JOINTS = tuple(name for leg in LEGS for name in joint_names(leg)) + (BACKBONE_JOINT,)


def parse_legs(text):
    """Parse ``"R2,L3"`` (or ``"R2 L3"``) into a tuple in canonical leg order; reject unknown names."""
    names = [n for n in text.replace(',', ' ').split() if n]
    for name in names:
        check_leg(name)
    if len(set(names)) != len(names):
        raise ValueError(f'leg listed twice in {text!r}')
    return tuple(leg for leg in LEGS if leg in names)

# Joint limits of AMOSIIv2 (MODEL.md §5), degrees, in the package's joint convention
# (+TC forward, +CTr up, FTi negative = tibia folded down). The URDF is generated from these.
TC_LIMIT_DEG = {LegType.FRONT: 70.0, LegType.MIDDLE: 60.0, LegType.HIND: 70.0}
CTR_LIMIT_DEG = 75.0
FTI_LIMITS_DEG = (-130.0, -20.0)
MAX_TORQUE = 26.75        # N m, every servo
MAX_VELOCITY = 10.47      # rad/s, every servo


def joint_limits_deg(leg):
    """((lo, hi) TC, (lo, hi) CTr, (lo, hi) FTi) of ``leg`` in degrees."""
    tc = TC_LIMIT_DEG[leg_type(leg)]
    return (-tc, tc), (-CTR_LIMIT_DEG, CTR_LIMIT_DEG), FTI_LIMITS_DEG
