"""Module I-IV and the motor mapping against MODEL.md §2-3."""
import math

import numpy as np
import pytest

from hexapod_hormone.core.config import CpgConfig
from hexapod_hormone.core.config import Config
from hexapod_hormone.core.controller import Controller
from hexapod_hormone.core.cpg import LegCpg, Pcpg, So2Oscillator, ctr_premotor, lifted_posture, stance_posture
from hexapod_hormone.core.legs import LEGS, joint_limits_deg

# MODEL.md §2 check values (b = 0): period in control steps.
PERIODS = {0.02: 106.6, 0.05: 66.7, 0.10: 44.5, 0.14: 35.9, 0.18: 30.4, 0.19: 29.3}


def oscillate(mi, steps=2000, config=CpgConfig()):
    osc = So2Oscillator(config, 1.0)
    return np.array([osc.step(mi) for _ in range(steps)])


def period(signal):
    up = np.where((signal[:-1] < 0) & (signal[1:] >= 0))[0]
    crossings = up + (-signal[up]) / (signal[up + 1] - signal[up])
    return float(np.mean(np.diff(crossings)))


@pytest.mark.parametrize('mi,expected', sorted(PERIODS.items()))
def test_oscillator_period_within_one_percent_of_model_check_value(mi, expected):
    assert period(oscillate(mi)[500:, 0]) == pytest.approx(expected, rel=0.01)


@pytest.mark.parametrize('mi', sorted(PERIODS))
def test_oscillator_amplitude_between_0_875_and_0_898(mi):
    amplitude = oscillate(mi)[500:, 0].max()
    assert 0.870 <= amplitude <= 0.900


def run_leg(leg, mi, steps=1500, config=CpgConfig()):
    cpg = LegCpg(leg, config)
    angles, pre = [], []
    for _ in range(steps):
        angles.append(cpg.step(mi))
        pre.append(cpg.premotor)
    return np.degrees(np.array(angles[500:])), np.array(pre[500:])


@pytest.mark.parametrize('mi', [0.02, 0.10, 0.19])
@pytest.mark.parametrize('leg', LEGS)
def test_tc_duty_factor_is_about_0_82(leg, mi):
    _, pre = run_leg(leg, mi)
    stance = np.mean(np.diff(pre[:, 0]) <= 0)
    assert 0.80 <= stance <= 0.86


# (TC lo, TC hi) reached in degrees, per leg type (MODEL.md §3), CTr 45..75, FTi -130..-120.
TC_RANGES = {'1': (0, 50), '2': (-30, 20), '3': (-60, -10)}


@pytest.mark.parametrize('leg', LEGS)
def test_amosii_mapping_spans_the_model_ranges(leg):
    angles, _ = run_leg(leg, 0.1)
    lo, hi = TC_RANGES[leg[1]]
    assert angles[:, 0].min() == pytest.approx(lo, abs=1.0)
    assert angles[:, 0].max() == pytest.approx(hi, abs=1.0)
    assert angles[:, 1].min() == pytest.approx(45.0, abs=0.01)
    assert 73.0 <= angles[:, 1].max() <= 75.0
    assert -130.0 <= angles[:, 2].min() and angles[:, 2].max() <= -120.0
    assert np.ptp(angles[:, 2]) > 5.0


@pytest.mark.parametrize('leg', LEGS)
def test_ctr_is_down_whenever_tc_is_not_rising(leg):
    _, pre = run_leg(leg, 0.1)
    not_rising = np.diff(pre[:, 0]) <= 0
    assert np.all(pre[1:, 1][not_rising] == -1.0)


@pytest.mark.parametrize('leg', LEGS)
def test_every_mapping_stays_inside_the_joint_limits(leg):
    for mapping in ('amosii', 'teaching'):
        angles, _ = run_leg(leg, 0.19, steps=800, config=CpgConfig(mapping=mapping))
        for column, (lo, hi) in enumerate(joint_limits_deg(leg)):
            assert lo <= angles[:, column].min() and angles[:, column].max() <= hi


@pytest.mark.parametrize('leg', ['L1', 'R2'])
@pytest.mark.parametrize('mapping', ['amosii', 'teaching'])
def test_ctr_premotor_inverts_the_ctr_mapping(leg, mapping):
    cpg = LegCpg(leg, CpgConfig(mapping=mapping))
    for _ in range(300):
        angles = cpg.step(0.1)
        command = cpg.premotor[1] if mapping == 'amosii' else 0.2 * cpg.oscillator.o[0] + 0.5
        assert ctr_premotor(angles[1], mapping) == pytest.approx(command, abs=1e-12)


def test_the_gland_gets_the_ctr_premotor_commands_not_the_angles():
    """MODEL.md §4: the stimulus correlates the contact with the CTr pre-motor command."""
    controller = Controller(Config())
    out = controller.step(np.zeros(6))
    assert controller._last_ctr == pytest.approx([leg.cpg.premotor[1] for leg in controller.legs], abs=1e-12)
    assert np.all(out.targets[:, 1] > 0.7)    # the angles (45..75 deg) the sim gets stay angles


@pytest.mark.parametrize('first', [1.0, 0.0])
def test_pcpg_remembers_only_completed_phases_and_starts_from_the_nominal_lengths(first):
    """MODEL.md §3: the phase the PCPG starts in is cut short by the initial state, so D_up and
    D_down stay nominal until a phase that began with a switch ends. A left leg's o1 starts at +1
    (up: its first up phase, about 2 steps, once set D_up to 2), a right leg's at -1 (down: it
    once set D_down to 1)."""
    config = CpgConfig()
    pcpg = Pcpg(config)
    other = 1.0 - first
    lengths = []
    for o1 in [first] * 5 + [other] * 10 + [first] * 3 + [other]:
        pcpg.step((o1, 0.0))
        lengths.append((pcpg.length[+1][0], pcpg.length[-1][0]))
    nominal = (config.pcpg_initial_up, config.pcpg_initial_down)
    assert lengths[:15] == [nominal] * 15                        # the first (cut) phase is not kept
    whole = {+1: 10, -1: config.pcpg_initial_down} if first == 0.0 else {+1: config.pcpg_initial_up, -1: 10}
    assert lengths[15] == (whole[+1], whole[-1])                 # then a whole phase of 10 steps
    assert lengths[18] == ((whole[+1], 3) if first == 0.0 else (3, whole[-1]))   # and one of 3
    assert pcpg.length[+1][1] == config.pcpg_initial_up and pcpg.length[-1][1] == config.pcpg_initial_down


def o1_trace(leg, mi=0.1, steps=300):
    cpg = LegCpg(leg, CpgConfig())
    trace = []
    for _ in range(steps):
        cpg.step(mi)
        trace.append(cpg.oscillator.o[0])
    return np.array(trace)


def test_same_side_legs_start_in_phase_and_sides_roughly_in_antiphase():
    assert [LegCpg(leg, CpgConfig()).oscillator.o for leg in LEGS] == [(1.0, 0.1)] * 3 + [(-1.0, 0.1)] * 3
    trace = {leg: o1_trace(leg) for leg in LEGS}
    assert np.array_equal(trace['L1'], trace['L3']) and np.array_equal(trace['R1'], trace['R2'])
    overlap = [np.dot(trace['L1'][100:200], trace['R1'][100 + k:200 + k]) for k in range(45)]
    assert abs(int(np.argmax(overlap)) - 44.5 / 2) <= 6


def test_tripod_groups_alternate():
    left = LegCpg('L1', CpgConfig(), tripod=True).oscillator.o[0]
    assert [LegCpg(leg, CpgConfig(), tripod=True).oscillator.o[0] for leg in LEGS] == \
        [left, -left, left, -left, left, -left]


def test_stance_and_lifted_postures_are_in_range():
    assert np.degrees(lifted_posture()).tolist() == pytest.approx([0.0, 75.0, -130.0])
    for leg in LEGS:
        tc, ctr, fti = np.degrees(stance_posture(leg))
        assert ctr == pytest.approx(45.0) and fti == pytest.approx(-125.0)
        assert math.isclose(tc, sum(TC_RANGES[leg[1]]) / 2)
