"""The PyBullet world: stance, open-loop walking, damage modes, determinism, refused input."""
import dataclasses
import math

import numpy as np
import pytest

from graph_harness import NEEDS_LIBX11

from hexapod_hormone.core.config import Config
from hexapod_hormone.core.cpg import LegCpg
from hexapod_hormone.core.legs import ALL_JOINTS, LEGS
from hexapod_hormone.core.cpg import stance_posture
from hexapod_hormone.sim.world import Observation, World
from hexapod_hormone.sim import display

STANCE = np.array([stance_posture(leg) for leg in LEGS])
STANCE_HEIGHT = 0.0383      # measured trunk-centre height in stance (m), MODEL.md §5: 3.7-4.6 cm
NOISY = {'sim.motor_noise_rad': 0.02, 'sim.contact_noise_n': 0.5, 'sim.heading_jitter_deg': 5.0}


@pytest.fixture(scope='module')
def world():
    with World(Config()) as w:
        yield w


@pytest.fixture
def fresh(world):
    world.reset()
    return world


def _gait(config):
    cpgs = [LegCpg(leg, config.cpg) for leg in LEGS]
    return lambda mi=0.1: np.array([c.step(mi) for c in cpgs])


def _run(world, steps, mi=0.1):
    gait = _gait(world.config)
    return [world.step(gait(mi)) for _ in range(steps)]


def _same(a, b):
    return all(np.array_equal(getattr(a, f.name), getattr(b, f.name)) for f in dataclasses.fields(Observation))


def test_observation_shapes_and_clock(fresh):
    obs = fresh.observe()
    assert (obs.t, obs.step) == (0.0, 0)
    assert obs.joint_positions.shape == obs.joint_velocities.shape == obs.joint_efforts.shape == (len(ALL_JOINTS),)
    assert obs.contacts.shape == (6,) and obs.position.shape == obs.rpy.shape == (3,)
    assert obs.orientation.shape == (4,) and not obs.position.flags.writeable
    assert obs.joint_positions[:18] == pytest.approx(STANCE.ravel(), abs=0.05)
    obs = fresh.step(STANCE)
    assert (obs.t, obs.step) == (pytest.approx(0.1), 1)
    assert _same(fresh.observe(), fresh.observe())
    assert fresh.mass == pytest.approx(7.848, abs=1e-6)


def test_stance_stands_on_six_feet_at_trunk_height_38_mm(fresh):
    observations = [fresh.step(STANCE) for _ in range(50)]
    contacts = np.array([o.contacts for o in observations])
    assert contacts.min() > 0.5
    assert contacts[-1].sum() == pytest.approx(fresh.mass * 9.81, rel=0.05)   # the belly carries nothing
    heights = np.array([o.position[2] for o in observations])
    assert 0.035 < heights.min() and heights.max() < 0.05
    assert heights.mean() == pytest.approx(STANCE_HEIGHT, abs=0.002)
    roll_pitch = np.degrees(np.array([o.rpy[:2] for o in observations]))
    assert np.abs(roll_pitch).max() < 2.0


def test_open_loop_cpg_walks_forward(fresh):
    start = fresh.observe()
    observations = _run(fresh, 200)                  # 20 s at MI 0.1
    end = observations[-1]
    assert end.position[0] - start.position[0] > 0.2          # measured 0.33 m
    assert abs(end.position[1] - start.position[1]) < 0.1
    assert min(o.position[2] for o in observations) > 0.025
    assert np.mean([o.power for o in observations]) > 0.1


def test_motor_velocity_is_limited(fresh):
    targets = STANCE.copy()
    targets[:, 1] = math.radians(75)                           # every femur up at once
    velocities = np.array([fresh.step(targets).joint_velocities for _ in range(3)])
    assert np.abs(velocities).max() < 10.47 * 1.05


def _lift_response(substeps, servo_rate):
    """R1's CTr angle (rad) one control step after it is commanded from stance to the lifted posture."""
    config = Config().replace({'sim.substeps': substeps, 'sim.servo_rate': servo_rate})
    with World(config) as world:
        world.step(STANCE)
        world.set_disabled(['R1'], 'lifted')
        return world.step(STANCE).joint_positions[list(ALL_JOINTS).index('R1_CTr')]


@pytest.mark.parametrize('substeps', [48, 96])
def test_the_servo_response_in_seconds_does_not_depend_on_the_physics_step(substeps):
    """PyBullet's position gain acts per physics step (target velocity = gain x error / step), so a
    fixed gain made the servos 2x stiffer at a 2x finer step. ``sim.servo_rate`` fixes the rate in
    1/s instead. Measured: 1.266 rad at 24 substeps, 1.264 at 48 and 1.262 at 96 with the rate
    held; 1.303 at 48 with the gain held (rate 48 1/s), 1.157 at 24 with the rate halved."""
    reference = _lift_response(24, 24.0)
    assert 1.2 < reference < 1.3                     # from 0.785 (stance) towards 1.309 (lifted)
    assert abs(_lift_response(substeps, 24.0) - reference) < 0.01
    assert abs(_lift_response(substeps, 24.0 * substeps / 24) - reference) > 0.03   # gain 0.1 held


def test_a_slower_servo_lags_more():
    assert _lift_response(24, 12.0) < _lift_response(24, 24.0) - 0.05


@pytest.mark.parametrize('leg', LEGS)
def test_lifted_leg_loses_contact_within_1_s_and_regains_it_when_restored(fresh, leg):
    k = LEGS.index(leg)
    fresh.set_disabled([leg], 'lifted')
    assert fresh.disabled == frozenset({leg})
    contacts = [fresh.step(STANCE).contacts for _ in range(30)]
    assert all(c[k] == 0.0 for c in contacts[10:])
    assert all(min(np.delete(c, k)) >= 0 for c in contacts)
    fresh.set_disabled([])
    assert fresh.disabled == frozenset()
    assert max(fresh.step(STANCE).contacts[k] for _ in range(10)) > 1.0


@pytest.mark.parametrize('leg', ['L1', 'R2', 'L3'])
def test_lifted_leg_stays_off_the_ground_while_walking(fresh, leg):
    k = LEGS.index(leg)
    _run(fresh, 20)
    fresh.set_disabled([leg])                                  # default mode: lifted
    contacts = [o.contacts[k] for o in _run(fresh, 40)]
    assert max(contacts[10:]) == 0.0


@pytest.mark.parametrize('leg', ['L1', 'L3'])
def test_limp_leg_has_no_torque_and_does_not_hold_its_posture(fresh, leg):
    k = LEGS.index(leg)
    gait = _gait(fresh.config)
    for _ in range(20):
        fresh.step(gait())
    fresh.set_disabled([leg], 'limp')
    observations = [fresh.step(gait()) for _ in range(30)]
    efforts = np.array([o.joint_efforts[3 * k:3 * k + 3] for o in observations])
    assert np.all(efforts == 0.0)
    angles = np.array([o.joint_positions[3 * k:3 * k + 3] for o in observations])
    assert np.degrees(angles.max(0) - angles.min(0)).max() > 3.0     # dragged along (measured 30-40 deg)


@pytest.mark.parametrize('leg', ['L1', 'R2', 'L3'])
def test_locked_leg_keeps_its_angles(fresh, leg):
    k = LEGS.index(leg)
    gait = _gait(fresh.config)
    for _ in range(20):
        fresh.step(gait())
    locked = fresh.observe().joint_positions[3 * k:3 * k + 3]
    fresh.set_disabled([leg], 'locked')
    angles = np.array([fresh.step(gait()).joint_positions[3 * k:3 * k + 3] for _ in range(30)])
    assert np.degrees(np.abs(angles - locked)).max() < 2.5


@pytest.mark.parametrize('mode', ['lifted', 'limp', 'locked'])
def test_restored_leg_follows_targets_again(fresh, mode):
    fresh.set_disabled(['R2', 'L3'], mode)
    for _ in range(10):
        fresh.step(STANCE)
    fresh.set_disabled([])
    for _ in range(20):
        obs = fresh.step(STANCE)
    assert obs.joint_positions[:18] == pytest.approx(STANCE.ravel(), abs=math.radians(3))
    assert obs.contacts.min() > 0


def test_disabled_set_replaces_the_previous_one(fresh):
    fresh.set_disabled(['R2', 'L3'])
    fresh.set_disabled(('L1',), 'locked')
    assert fresh.disabled == frozenset({'L1'})
    fresh.reset()
    assert fresh.disabled == frozenset()


def _trajectory(world, steps=30):
    world.reset()
    return np.array([np.concatenate([o.position, o.orientation, o.contacts, o.joint_positions,
                                     o.joint_efforts, [o.power]]) for o in _run(world, steps)])


@pytest.mark.parametrize('overrides', [{}, NOISY], ids=['quiet', 'noisy'])
def test_same_seed_gives_identical_trajectories(overrides):
    config = Config().replace(overrides)
    with World(config) as a, World(config) as b:
        first = _trajectory(a)
        assert np.array_equal(first, _trajectory(b))
        assert np.array_equal(first, _trajectory(a))           # reset() reproduces the run too


@pytest.mark.parametrize('overrides', [{}, NOISY], ids=['quiet', 'noisy'])
def test_skipping_the_power_readout_changes_nothing_else(overrides):
    config = Config().replace(overrides)
    with World(config) as measured, World(config, measure_power=False) as unmeasured:
        a, b = _trajectory(measured), _trajectory(unmeasured)
        assert np.all(a[:, -1] > 0) and np.all(np.isnan(b[:, -1]))
        assert np.array_equal(a[:, :-1], b[:, :-1])
        assert math.isnan(unmeasured.reset().power)


def test_different_seeds_with_noise_differ():
    with World(Config().replace({**NOISY, 'seed': 1})) as a, \
            World(Config().replace({**NOISY, 'seed': 2})) as b:
        assert not np.array_equal(_trajectory(a, 5), _trajectory(b, 5))
        yaw_a, yaw_b = a.reset().rpy[2], b.reset().rpy[2]
        assert yaw_a != yaw_b and max(abs(yaw_a), abs(yaw_b)) < math.radians(5.5)


def test_contact_noise_keeps_feet_in_the_air_at_zero():
    with World(Config().replace({'sim.contact_noise_n': 5.0})) as w:
        w.set_disabled(['L1'])
        contacts = np.array([w.step(STANCE).contacts for _ in range(20)])
        assert np.all(contacts[10:, 0] == 0.0) and contacts.min() >= 0.0


def _bad_targets():
    nan, inf = STANCE.copy(), STANCE.copy()
    nan[2, 1], inf[4, 0] = np.nan, np.inf
    partial = {leg: STANCE[i] for i, leg in enumerate(LEGS) if leg != 'R3'}
    return {'shape_5x3': STANCE[:5], 'flat_18': STANCE.ravel(), 'nan': nan, 'inf': inf,
            'text': 'forward', 'ragged': [[0, 0, 0]] * 5 + [[0, 0]],
            'unknown_leg': {**dict(zip(LEGS, STANCE)), 'X9': STANCE[0]}, 'missing_leg': partial,
            'dict_row_shape': {**dict(zip(LEGS, STANCE)), 'L2': [0.1, 0.2]},
            # numpy would take these as floats: text numbers, booleans, complex (imaginary part dropped)
            'text_numbers': STANCE.astype(str), 'booleans': STANCE > 0, 'complex': STANCE + 0j,
            'dict_text_row': {**dict(zip(LEGS, STANCE)), 'R1': ['0.1', '0.2', '0.3']}}


@pytest.mark.parametrize('name', list(_bad_targets()))
def test_bad_targets_are_refused_and_change_nothing(fresh, name):
    fresh.step(STANCE)
    before = fresh.observe()
    with pytest.raises(ValueError):
        fresh.step(_bad_targets()[name])
    assert _same(before, fresh.observe())


@pytest.mark.parametrize('legs, mode', [(['L4'], None), (['R2', 'r3'], None), ('R2', None), (3, None),
                                        (['R2'], 'broken'), (['R2'], 'LIFTED')])
def test_bad_damage_requests_are_refused_and_change_nothing(fresh, legs, mode):
    fresh.set_disabled(['L1'], 'locked')
    fresh.step(STANCE)
    before = fresh.observe()
    with pytest.raises(ValueError):
        fresh.set_disabled(legs, mode)
    assert fresh.disabled == frozenset({'L1'})
    assert _same(before, fresh.observe())


def test_dict_targets_equal_array_targets():
    config = Config()
    with World(config) as a, World(config) as b:
        assert _same(a.step(STANCE), b.step(dict(zip(reversed(LEGS), STANCE[::-1]))))


def test_render_returns_an_rgb_image(fresh):
    image = fresh.render(64, 48)
    assert image.shape == (48, 64, 3) and image.dtype == np.uint8
    assert image.std() > 5
    with pytest.raises(ValueError):
        fresh.render(0, 48)


def test_closed_world_refuses_use():
    w = World(Config().replace({'sim.settle_time': 0.0}))
    w.close()
    w.close()
    with pytest.raises(RuntimeError):
        w.observe()


@pytest.mark.parametrize('display,message', [(None, 'DISPLAY is not set'),
                                             pytest.param(':87', 'cannot connect to the X display DISPLAY=:87',
                                                          marks=NEEDS_LIBX11)])
def test_a_gui_world_without_a_display_raises_instead_of_ending_the_process(monkeypatch, display, message):
    monkeypatch.delenv('DISPLAY', raising=False)
    if display:
        monkeypatch.setenv('DISPLAY', display)       # no X server listens there
    with pytest.raises(RuntimeError, match=message):
        World(Config().replace({'gui': True}))


def test_without_libx11_to_ask_the_display_is_left_to_pybullet(monkeypatch):
    monkeypatch.setenv('DISPLAY', ':87')
    monkeypatch.setattr(display.ctypes.util, 'find_library', lambda name: None)
    assert display.window_problem() == ''
