"""The gland (MODEL.md §4, Eqs. 1-4) with numbers computed by hand."""
import numpy as np
import pytest

from hexapod_hormone.core.config import HormoneConfig
from hexapod_hormone.core.hormone import HormoneGland, abs_pearson, concentration_step, frequency_input

# H_G = 0.5 at every step, one receptor bound, H_C(0) = 0:
#   clearance  H = 0.781*H + 0.1095 -> 0.1095, 0.1950195, 0.26181023
#   retention  H = 0.218*H + 0.1095 -> 0.1095, 0.133371, 0.138574878
HAND = {'clearance': [0.1095, 0.1950195, 0.26181023], 'retention': [0.1095, 0.133371, 0.138574878]}


@pytest.mark.parametrize('convention', sorted(HAND))
def test_three_steps_match_hand_computation(convention):
    config = HormoneConfig(decay_convention=convention)
    h, values = 0.0, []
    for _ in range(3):
        h, _ = concentration_step(h, 0.5, 1, config)
        values.append(h)
    assert values == pytest.approx(HAND[convention], abs=1e-9)


def steady_state(stimulus, bound, binding_on, convention='clearance'):
    config, h = HormoneConfig(decay_convention=convention), 0.0
    for _ in range(500):
        h, _ = concentration_step(h, stimulus, bound, config, binding_on)
    return h


@pytest.mark.parametrize('stimulus', [0.1, 0.4, 0.8])
def test_steady_state_equals_stimulus_with_one_receptor_bound(stimulus):
    assert steady_state(stimulus, 1, True) == pytest.approx(stimulus, rel=1e-9)


@pytest.mark.parametrize('stimulus', [0.1, 0.4, 0.8])
def test_ahm_steady_state_is_alpha_over_beta_times_stimulus(stimulus):
    assert steady_state(stimulus, 6, False) == pytest.approx(1.0023 * stimulus, rel=1e-4)


def test_retention_steady_state_is_0_28_of_stimulus():
    assert steady_state(1.0, 1, True, 'retention') == pytest.approx(0.219 / 0.782, rel=1e-9)


def test_binding_is_gamma_times_previous_concentration_times_bound_receptors():
    h, binding = concentration_step(0.4, 0.0, 6, HormoneConfig())
    assert binding == pytest.approx(0.0005 * 0.4 * 6)
    assert h == pytest.approx(0.4 - 0.2185 * 0.4 - 0.0012)


@pytest.mark.parametrize('previous,stimulus,expected', [(1.0, 1.0, 1.0), (0.0, 0.0, 0.0)])
def test_concentration_is_clipped_to_unit_interval(previous, stimulus, expected):
    config = HormoneConfig(alpha=1.0, beta=0.0, gamma=1.0)
    h, _ = concentration_step(previous, stimulus, 0 if stimulus else 6, config)
    assert h == expected
    assert concentration_step(0.5, 0.0, 6, config)[0] == 0.0


@pytest.mark.parametrize('h,mi', [(0.0, 0.02), (0.5, 0.105), (1.0, 0.19), (-0.3, 0.02), (1.7, 0.19)])
def test_frequency_input_mapping_eq4_with_clip(h, mi):
    assert frequency_input(h, HormoneConfig()) == pytest.approx(mi)


def healthy_window(n=50, legs=6):
    """CTr command high in swing, low in stance; the loaded foot pushes in stance (anti-correlated)."""
    phase = np.arange(n)[:, None] + np.arange(legs)[None, :] * 7
    ctr = np.where(phase % 10 < 2, 1.3, 0.8)
    contact = np.where(phase % 10 < 2, 0.0, 12.0)
    return contact, ctr


def feed(gland, contact, ctr):
    for c, u in zip(contact, ctr):
        gland.update(c, u, None)
    return gland.stimulus


def test_stimulus_is_one_for_perfectly_anticorrelated_signals():
    assert feed(HormoneGland(HormoneConfig(), 'iahm'), *healthy_window()) == pytest.approx(1.0)


def test_stimulus_is_zero_for_flat_contact_signal():
    contact, ctr = healthy_window()
    assert feed(HormoneGland(HormoneConfig(), 'iahm'), np.full_like(contact, 9.0), ctr) == 0.0


def test_two_legs_without_contact_give_four_sixths_of_healthy():
    contact, ctr = healthy_window()
    healthy = feed(HormoneGland(HormoneConfig(), 'iahm'), contact, ctr)
    contact[:, [2, 4]] = 0.0  # L3 and R2
    assert feed(HormoneGland(HormoneConfig(), 'iahm'), contact, ctr) == pytest.approx(4 / 6 * healthy)


def test_disabled_legs_count_as_no_contact():
    contact, ctr = healthy_window()
    gland = HormoneGland(HormoneConfig(), 'iahm')
    enabled = [True, True, False, True, False, True]
    for c, u in zip(contact, ctr):
        gland.update(c, u, None, enabled)
    assert gland.stimulus == pytest.approx(4 / 6)
    assert gland.correlations[[2, 4]].tolist() == [0.0, 0.0]


def test_binary_contact_signal_thresholds_force():
    gland = HormoneGland(HormoneConfig(contact_signal='binary', contact_threshold=2.0), 'iahm')
    assert gland.contact_signal([0.0, 1.9, 2.1, 50.0, 2.0, 0.0]).tolist() == [0, 0, 1, 1, 0, 0]


@pytest.mark.parametrize('switch', [
    {'contact_signal': 'binary'},
    {'contact_signal': 'binary', 'contact_threshold': 20.0},
])
def test_a_live_change_of_contact_signal_applies_to_the_whole_window(switch):
    """The gland node takes contact_signal and contact_threshold live: from the next update on, the
    correlations are those of a gland that had used the new signal all along (no mixed window)."""
    rng = np.random.default_rng(3)
    contact, ctr = healthy_window(n=80)
    contact = contact * rng.uniform(0.5, 1.5, contact.shape)      # forces vary; binary contact does not
    changed, reference = HormoneGland(HormoneConfig(), 'iahm'), HormoneGland(HormoneConfig(**switch), 'iahm')
    enabled = [True, True, True, True, False, True]
    for k, (c, u) in enumerate(zip(contact, ctr)):
        if k == 60:
            changed.config = HormoneConfig(**switch)
        changed.update(c, u, None, enabled)
        reference.update(c, u, None, enabled)
    assert changed.correlations.tolist() == reference.correlations.tolist()
    assert changed.stimulus == reference.stimulus


def test_window_is_zero_padded_at_start():
    contact, ctr = healthy_window(n=10)
    gland = HormoneGland(HormoneConfig(), 'iahm')
    feed(gland, contact, ctr)
    assert 0.0 < gland.stimulus < 1.0


def test_first_update_without_command_records_nothing():
    gland = HormoneGland(HormoneConfig(), 'iahm')
    assert gland.update(np.full(6, 10.0)) == 0.0 and gland.stimulus == 0.0


def test_abs_pearson_handles_sign_and_constant_columns():
    x = np.array([[0.0, 1.0, 5.0], [1.0, 2.0, 5.0], [2.0, 0.0, 5.0]])
    y = np.array([[2.0, 1.0, 1.0], [1.0, 2.0, 2.0], [0.0, 0.0, 3.0]])
    assert abs_pearson(np.hstack((x, y))).tolist() == pytest.approx([1.0, 1.0, 0.0])
