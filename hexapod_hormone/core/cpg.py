"""One leg's central pattern generator: modules I-IV, pre-motor neurons and motor mapping.

MODEL.md §2-3 (after the AMOSII modular neural controller). Every network is a synchronous
discrete-time tanh network: each connection is one control step of delay. :class:`LegCpg`
updates the layers from the motor end back to the oscillator, so that every layer reads the
outputs its upstream layer had at the previous step.
"""
import math

import numpy as np

from .legs import CTR_LIMIT_DEG, LEGS, LegType, check_leg, joint_limits_deg, leg_type, side_sign

# Inputs of the PSN/VRN (MODEL.md §3): I2 = 1 walks forward, I3 = I4 = -1.
I0, I2, I3, I4 = 0.0, 1.0, -1.0, -1.0
VRN_C, VRN_D = 1.7246, -2.48285

# AMOSIIv2 motor ranges (deg) and the pre-motor spans that reach them (MODEL.md §3).
TC_RANGE_DEG = {LegType.FRONT: (0.0, 50.0), LegType.MIDDLE: (-30.0, 20.0), LegType.HIND: (-60.0, -10.0)}
TC_PREMOTOR_SPAN = 0.91
CTR_RANGE_DEG = (45.0, 75.0)      # stance .. swing peak
FTI_RANGE_DEG = (-130.0, -120.0)
FTI_PREMOTOR_SPAN = 1.5
# The folded, raised posture of a disabled ("lifted") leg (MODEL.md §6): TC 0, CTr up, FTi flexed.
LIFTED_POSTURE_DEG = (0.0, 75.0, -130.0)
# Tripod baseline: legs of group A start at o1 = +1, group B at o1 = -1.
TRIPOD_GROUP_A = ('L1', 'R2', 'L3')


def _linear(u, span, lo, hi):
    """Map ``u`` in [-span, span] (clipped) linearly onto [lo, hi]."""
    u = min(max(u, -span), span)
    return lo + (u + span) / (2.0 * span) * (hi - lo)


class So2Oscillator:
    """Module I, the two-neuron SO(2) oscillator (MODEL.md §2).

    a1(t+1) = w*o1 + (c + MI)*o2 + b,  a2(t+1) = -(c + MI)*o1 + w*o2 + b,  o = tanh(a).
    """

    def __init__(self, config, o1):
        self.w, self.c, self.b = config.self_weight, config.cross_weight, config.bias
        self.o = (o1, 0.1)

    def step(self, frequency_input):
        o1, o2 = self.o
        k = self.c + frequency_input
        self.o = (math.tanh(self.w * o1 + k * o2 + self.b), math.tanh(-k * o1 + self.w * o2 + self.b))
        return self.o


class Pcpg:
    """Module II: turns each oscillator output into a fast-rise, slow-fall ramp (MODEL.md §3).

    set_k = +1 while o_k >= threshold; y_k = 2*up/D_up - 1 while up, -2*down/D_down + 1 while down,
    where D_up and D_down are the lengths of the last completed up and down phases. A completed
    phase began and ended with a switch of set_k: the phase the PCPG starts in (up for a left leg's
    o1, which starts at +1; down otherwise) is cut short by the initial state, so it leaves the
    nominal length in place (MODEL.md §3).
    """

    def __init__(self, config):
        self.threshold = config.pcpg_threshold
        self.state = [None, None]          # set by the first input, without a switch
        self.count = [0, 0]
        self.switched = [False, False]     # whether the current phase began with a switch
        self.length = {+1: [config.pcpg_initial_up] * 2, -1: [config.pcpg_initial_down] * 2}
        self.y = (-1.0, -1.0)

    def step(self, o):
        y = []
        for k in (0, 1):
            state = 1 if o[k] >= self.threshold else -1
            if self.state[k] is None:
                self.state[k] = state
            elif state != self.state[k]:
                if self.switched[k]:
                    self.length[self.state[k]][k] = max(self.count[k], 1)
                self.state[k], self.count[k], self.switched[k] = state, 0, True
            self.count[k] += 1
            ramp = self.count[k] / self.length[state][k]
            y.append(min(max(2.0 * ramp - 1.0 if state > 0 else -2.0 * ramp + 1.0, -1.0), 1.0))
        self.y = tuple(y)
        return self.y


class Psn:
    """Module III, the phase switching network (12 neurons, weights of MODEL.md §3)."""

    def __init__(self):
        self.p = [0.0] * 12

    def step(self, y):
        p, t = self.p, math.tanh
        self.p = [
            t(-1.0 * I2 + 1.0), t(1.0 * I2),
            t(0.5 * y[0] - 5 * p[0]), t(0.5 * y[1] - 5 * p[1]),
            t(0.5 * y[1] - 5 * p[0]), t(0.5 * y[0] - 5 * p[1]),
            t(0.5 * p[2] + 0.5), t(0.5 * p[3] + 0.5), t(0.5 * p[4] + 0.5), t(0.5 * p[5] + 0.5),
            t(3 * p[6] + 3 * p[7] - 1.35), t(3 * p[8] + 3 * p[9] - 1.35),
        ]
        return self.p


class Vrn:
    """Module IV, one side's velocity regulating network (7 neurons, MODEL.md §3); v6 ~ v0*v1."""

    def __init__(self, leg):
        self.side_input = I3 if side_sign(leg) > 0 else I4
        self.v = [0.0] * 7

    def step(self, p11):
        v, t, c, d = self.v, math.tanh, VRN_C, VRN_D
        s, x = v[0] + v[1], v[0] - v[1]
        self.v = [t(1.75 * p11), t(5.0 * self.side_input),
                  t(c * s + d), t(-c * s + d), t(c * x + d), t(-c * x + d),
                  t(0.5 * v[2] + 0.5 * v[3] - 0.5 * v[4] - 0.5 * v[5])]
        return self.v


def premotor(kind, p, v, tc_previous):
    """Pre-motor neurons (TC, CTr, FTi) of a leg of ``kind`` from PSN ``p`` and VRN ``v``.

    CTr is forced to -1 (foot down) whenever TC is not rising (stance).
    """
    tc = math.tanh(-2.5 * v[6] - 10.0 * I0)
    ctr = math.tanh(5.0 * p[11] - 0.5) if tc > tc_previous else -1.0
    if kind is LegType.FRONT:
        fti = -1.5 * math.tanh(-5.0 * p[11] - 0.5)
    elif kind is LegType.HIND:
        fti = 1.5 * math.tanh(-5.0 * p[11] - 0.5)
    else:
        fti = -1.2 * math.tanh(5.0 * p[10] - 0.5)
    return tc, ctr, fti


def amosii_angles(kind, tc, ctr, fti):
    """AMOSIIv2 motor mapping (MODEL.md §3): pre-motor values to joint angles (TC, CTr, FTi) in rad."""
    return (math.radians(_linear(tc, TC_PREMOTOR_SPAN, *TC_RANGE_DEG[kind])),
            math.radians(_linear(ctr, 1.0, *CTR_RANGE_DEG)),
            math.radians(_linear(fti, FTI_PREMOTOR_SPAN, *FTI_RANGE_DEG)))


def ctr_premotor(angle, mapping):
    """The CTr pre-motor command in [-1, 1] behind a CTr target ``angle`` (rad, float or array):
    the inverse of the CTr motor mapping (``amosii``: :func:`amosii_angles`; ``teaching``: the
    servo command of :func:`teaching_angles`). The gland correlates the foot contact with it
    (MODEL.md §4), so its zero-padded window starts at pre-motor 0, mid-range."""
    lo, hi = CTR_RANGE_DEG if mapping == 'amosii' else (-CTR_LIMIT_DEG, CTR_LIMIT_DEG)
    return 2.0 * (np.degrees(angle) - lo) / (hi - lo) - 1.0


def teaching_angles(leg, o):
    """Teaching-code fallback: TC = 0.5*o2, CTr = 0.2*o1 + 0.5, FTi = 0.2*o1 - 0.9 as servo
    commands in [-1, 1], each spread linearly over its joint's limits; returns (TC, CTr, FTi) in rad."""
    commands = (0.5 * o[1], 0.2 * o[0] + 0.5, 0.2 * o[0] - 0.9)
    return tuple(math.radians(_linear(u, 1.0, lo, hi)) for u, (lo, hi) in zip(commands, joint_limits_deg(leg)))


def stance_posture(leg):
    """The posture the robot starts in (rad): mid TC range, CTr at stance, FTi mid range."""
    kind = leg_type(check_leg(leg))
    return np.radians([sum(TC_RANGE_DEG[kind]) / 2, CTR_RANGE_DEG[0], sum(FTI_RANGE_DEG) / 2])


def stance_targets():
    """(6, 3) stance targets of all legs in LEGS order (rad)."""
    return np.array([stance_posture(leg) for leg in LEGS])


def lifted_posture():
    """The folded, raised posture of a disabled leg (rad), MODEL.md §6."""
    return np.radians(LIFTED_POSTURE_DEG)


def initial_o1(leg, tripod=False):
    """Initial o1 (MODEL.md §2): +1 left, -1 right; for the tripod baseline +1 in group A."""
    if tripod:
        return 1.0 if leg in TRIPOD_GROUP_A else -1.0
    return float(side_sign(leg))


class LegCpg:
    """One leg's CPG network (modules I-IV, pre-motor neurons, motor mapping).

    ``step(frequency_input)`` advances one control step and returns the joint targets
    (TC, CTr, FTi) in rad as a tuple of floats; ``premotor`` holds the last pre-motor values.
    """

    def __init__(self, leg, config, tripod=False):
        self.leg = check_leg(leg)
        self.kind = leg_type(leg)
        self.mapping = config.mapping
        self.oscillator = So2Oscillator(config, initial_o1(leg, tripod))
        self.pcpg = Pcpg(config)
        self.psn = Psn()
        self.vrn = Vrn(leg)
        self.premotor = (0.0, -1.0, 0.0)

    def step(self, frequency_input):
        self.premotor = premotor(self.kind, self.psn.p, self.vrn.v, self.premotor[0])
        self.vrn.step(self.psn.p[11])
        self.psn.step(self.pcpg.y)
        self.pcpg.step(self.oscillator.o)
        self.oscillator.step(frequency_input)
        if self.mapping == 'teaching':
            return teaching_angles(self.leg, self.oscillator.o)
        return amosii_angles(self.kind, *self.premotor)
