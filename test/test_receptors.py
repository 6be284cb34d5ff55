"""Receptor schedules and sample-and-hold (MODEL.md §4)."""
import numpy as np
import pytest

from hexapod_hormone.core.config import Config, HormoneConfig
from hexapod_hormone.core.controller import Controller
from hexapod_hormone.core.legs import LEGS
from hexapod_hormone.core.receptors import Receptor, bound_legs, receptor_bound


def test_round_robin_slot_sequence_over_240_steps():
    active = [LEGS[bound_legs('round_robin', 20, t).index(True)] for t in range(240)]
    expected = [leg for leg in LEGS for _ in range(20)] * 2
    assert active == expected
    assert all(sum(bound_legs('round_robin', 20, t)) == 1 for t in range(240))


def test_staggered_switches_leg_i_on_at_step_20i_and_keeps_it_on():
    for i, leg in enumerate(LEGS):
        states = [receptor_bound('staggered', 20, leg, t) for t in range(200)]
        assert states == [False] * (20 * i) + [True] * (200 - 20 * i)


@pytest.mark.parametrize('step', [0, 7, 119, 1000])
def test_always_binds_every_leg(step):
    assert bound_legs('always', 20, step) == (True,) * 6


def test_sample_and_hold_keeps_inactive_legs_frequency_input():
    receptor = Receptor('L2', 'round_robin', 20, HormoneConfig())
    assert receptor.frequency_input == pytest.approx(0.02)
    values = [receptor.update(t, t / 100.0) for t in range(60)]
    assert values[:20] == [pytest.approx(0.02)] * 20           # L1's slot: L2 holds MI(0)
    assert values[20:40] == pytest.approx([0.17 * t / 100 + 0.02 for t in range(20, 40)])
    assert values[40:] == [pytest.approx(0.17 * 0.39 + 0.02)] * 20  # held from the last bound step


def test_unknown_schedule_is_refused():
    with pytest.raises(ValueError, match='unknown receptor schedule'):
        receptor_bound('sometimes', 20, 'L1', 0)


def run_controller(mechanism, steps=300, seed=0):
    controller = Controller(Config(mechanism=mechanism))
    rng = np.random.default_rng(seed)
    return [controller.step(rng.random(6) * 20) for _ in range(steps)]


def test_ahm_gives_all_legs_identical_frequency_input_at_every_step():
    for out in run_controller('ahm'):
        assert np.all(out.frequency_inputs == out.frequency_inputs[0]) and out.receptors.all()
        assert out.binding == 0.0


def test_iahm_binds_one_leg_at_a_time_and_removes_hormone():
    outs = run_controller('iahm')
    assert all(out.receptors.sum() == 1 for out in outs)
    assert any(out.binding > 0 for out in outs)
    assert len({tuple(out.frequency_inputs) for out in outs[150:]}) > 1
