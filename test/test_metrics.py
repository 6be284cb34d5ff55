"""Metrics on synthetic trajectories with known answers: a straight line, a circle, a fall, damage."""
import math

import numpy as np
import pytest

from hexapod_hormone.core.legs import LEGS
from hexapod_hormone.experiments import metrics as m
from hexapod_hormone.experiments.closed_loop import COLUMNS

DT = 0.1


def trajectory(n, damage_at=None, power=None, mass=8.0, **cols):
    """A synthetic run of ``n`` control steps; unspecified columns are 0 (contacts 10 N, legs enabled)."""
    data = np.zeros((n, len(COLUMNS)))
    data[:, COLUMNS.index('t')] = np.arange(n) * DT
    data[:, COLUMNS.index('z')] = 0.042
    for leg in LEGS:
        data[:, COLUMNS.index(f'contact_{leg}')] = 10.0
        data[:, COLUMNS.index(f'enabled_{leg}')] = 1.0
    for name, value in cols.items():
        data[:, COLUMNS.index(name)] = value
    return m.Trajectory(data, DT, mass, None if power is None else np.full(n, power), damage_at)


def test_straight_line_gives_distance_speed_and_no_drift():
    n = 3000
    t = np.arange(n) * DT
    traj = trajectory(n, power=5.0, x=0.02 * t)
    values = m.compute_metrics(traj)
    assert values['distance_x'] == pytest.approx(0.02 * t[-1])
    assert values['path_length'] == pytest.approx(0.02 * t[-1])
    assert values['forward_speed'] == pytest.approx(0.02)
    assert values['heading_drift'] == pytest.approx(0.0)
    assert values['lateral_drift'] == pytest.approx(0.0)
    assert values['com_height_mean'] == pytest.approx(4.2)
    assert values['com_height_sd'] == pytest.approx(0.0, abs=1e-9)
    assert values['falls'] == 0
    assert values['cost_of_transport'] == pytest.approx(5.0 * (n - 1) * DT / (8.0 * m.GRAVITY * 0.02 * t[-1]))
    assert 'adaptation_time' not in values


def test_circle_gives_unwrapped_heading_and_arc_length():
    n, radius, omega = 3000, 0.5, 2 * math.pi / 100.0      # three full turns in 300 s
    t = np.arange(n) * DT
    yaw = omega * t
    traj = trajectory(n, x=radius * np.sin(yaw), y=radius * (1 - np.cos(yaw)),
                      yaw=np.angle(np.exp(1j * yaw)))     # wrapped to (-pi, pi] as recorded
    values = m.compute_metrics(traj)
    assert values['heading_drift'] == pytest.approx(math.degrees(yaw[-1]), rel=1e-6)
    assert values['path_length'] == pytest.approx(radius * yaw[-1], rel=1e-4)
    assert values['distance_x'] == pytest.approx(radius * math.sin(yaw[-1]), abs=1e-9)
    assert values['lateral_drift'] == pytest.approx(radius * (1 - math.cos(yaw[-1])), abs=1e-9)
    assert values['cost_of_transport'] is None           # no power recorded


def test_heave_and_roll_sd_of_a_sinusoid():
    n = 2000
    t = np.arange(n) * DT
    traj = trajectory(n, z=0.04 + 0.002 * np.sin(2 * math.pi * t / 5.0),
                      roll=np.radians(3.0) * np.sin(2 * math.pi * t / 5.0))
    assert m.com_height_mean(traj) == pytest.approx(4.0, abs=1e-6)
    assert m.com_height_sd(traj) == pytest.approx(0.2 / math.sqrt(2), rel=1e-3)
    assert m.roll_sd(traj) == pytest.approx(3.0 / math.sqrt(2), rel=1e-3)
    assert m.pitch_sd(traj) == pytest.approx(0.0)
    pitched = trajectory(n, pitch=np.radians(2.0) * np.cos(2 * math.pi * t / 4.0))
    assert m.pitch_sd(pitched) == pytest.approx(2.0 / math.sqrt(2), rel=1e-3) and m.roll_sd(pitched) == 0.0


def test_fall_is_counted_once_when_the_trunk_tips_over():
    n = 500
    roll = np.radians(np.clip((np.arange(n) - 200) * 1.0, 0, 90))   # tips over from step 200, stays down
    assert m.falls(trajectory(n, roll=roll)) == 1
    rock = np.zeros(n)
    rock[100:150] = rock[300:320] = np.radians(70.0)                 # two separate excursions past 60 deg
    assert m.falls(trajectory(n, pitch=rock)) == 2
    assert m.falls(trajectory(n, roll=np.radians(np.full(n, 59.0)))) == 0


def test_a_trunk_resting_near_the_fall_angle_is_one_fall():
    n = 3000
    rng = np.random.default_rng(0)
    roll = np.where(np.arange(n) >= 500, np.radians(61.0 + rng.normal(0.0, 2.0, n)), 0.0)
    assert np.count_nonzero(np.diff((roll > np.radians(60.0)).astype(int)) == 1) > 100   # crossings
    assert m.falls(trajectory(n, roll=roll)) == 1
    back = roll.copy()
    back[1500:1600] = np.radians(20.0)                      # back within 30 deg, then over again
    assert m.falls(trajectory(n, roll=back)) == 2


def test_negative_distance_has_no_cost_of_transport():
    n = 100
    assert m.cost_of_transport(trajectory(n, power=5.0, x=-0.001 * np.arange(n))) is None


def test_damage_metrics_of_a_turn_that_straightens_out():
    """Walk 0.02 m/s; damage at 90 s; turn at 3 deg/s for 20 s at half speed; then straight at full speed."""
    n, td, turn = 3000, 90.0, 20.0
    t = np.arange(n) * DT
    rate = np.where((t >= td) & (t < td + turn), math.radians(3.0), 0.0)
    speed = np.where((t >= td) & (t < td + turn), 0.01, 0.02)
    yaw = np.concatenate([[0.0], np.cumsum(rate[:-1] * DT)])
    x = np.concatenate([[0.0], np.cumsum(speed[:-1] * DT)])
    values = m.compute_metrics(trajectory(n, damage_at=td, x=x, yaw=yaw))
    assert values['heading_drift_after_damage'] == pytest.approx(60.0, abs=0.01)
    assert values['speed_before_damage'] == pytest.approx(0.02)
    assert values['speed_after_damage'] == pytest.approx((x[-1] - x[900]) / (t[-1] - td))
    # the centred 10 s average rate falls to 0.5 deg/s once 10*0.5/3 = 1.67 s of the window overlap the turn
    assert values['adaptation_time'] == pytest.approx(turn + m.RATE_WINDOW_S / 2 - m.RATE_WINDOW_S * 0.5 / 3.0,
                                                      abs=0.11)
    assert values['recovered'] == 1.0


@pytest.mark.parametrize('pause', [0.0, 20.0, 60.0])
def test_adaptation_time_of_a_stop_is_the_restart(pause):
    """Walk 0.02 m/s, stop at the damage instant for ``pause`` s, walk on: a centred window puts the
    speed's 50 % crossing at the restart itself (a forward window dated it 5 s early)."""
    n, td = 3000, 90.0
    t = np.arange(n) * DT
    x = 0.02 * np.where(t < td, t, np.maximum(t - td - pause, 0.0) + td)
    values = m.compute_metrics(trajectory(n, damage_at=td, x=x))
    assert values['adaptation_time'] == pytest.approx(pause, abs=0.11)
    assert values['recovered'] == 1.0


def test_adaptation_time_is_null_when_the_robot_keeps_circling():
    n, td = 3000, 90.0
    t = np.arange(n) * DT
    yaw = np.where(t >= td, math.radians(2.0) * (t - td), 0.0)
    values = m.compute_metrics(trajectory(n, damage_at=td, x=0.02 * t, yaw=yaw))
    assert values['adaptation_time'] is None and values['recovered'] == 0.0   # not recovered
    assert values['heading_drift_after_damage'] == pytest.approx(2.0 * (t[-1] - td), rel=1e-6)


def test_adaptation_time_uses_no_data_from_before_the_damage():
    """Turning at 2 deg/s until the damage, straight after it: recovered at the damage instant. A
    centred window reaching back before it would have read 2.5 s."""
    n, td = 3000, 90.0
    t = np.arange(n) * DT
    yaw = np.radians(2.0) * np.minimum(t, td)
    values = m.compute_metrics(trajectory(n, damage_at=td, x=0.02 * t, yaw=yaw))
    assert values['adaptation_time'] == pytest.approx(0.0) and values['recovered'] == 1.0


@pytest.mark.parametrize('n,recovered', [(900 + 149, None), (900 + 151, 1.0)])
def test_recovery_is_undetermined_when_the_run_ends_too_soon_after_the_damage(n, recovered):
    """The test needs RATE_WINDOW_S / 2 + RECOVERY_HOLD_S = 15 s after the damage at 90 s."""
    t = np.arange(n) * DT
    values = m.compute_metrics(trajectory(n, damage_at=90.0, x=0.02 * t))
    assert values['recovered'] == recovered
    assert values['adaptation_time'] == (None if recovered is None else pytest.approx(0.0))


def test_after_damage_metrics_cover_the_paper_3_5_min():
    """A 400 s run that circles at 2 deg/s from the damage at 90 s: the drift and the speed after
    damage are those of the 210 s after it, not of the 310 s to the end."""
    n, td = 4000, 90.0
    t = np.arange(n) * DT
    yaw = np.where(t >= td, math.radians(2.0) * (t - td), 0.0)
    x = np.where(t < td + m.AFTER_DAMAGE_S, 0.02 * t, 0.02 * (td + m.AFTER_DAMAGE_S))   # stops after
    values = m.compute_metrics(trajectory(n, damage_at=td, x=x, yaw=yaw))
    assert values['heading_drift_after_damage'] == pytest.approx(2.0 * m.AFTER_DAMAGE_S, rel=1e-6)
    assert values['speed_after_damage'] == pytest.approx(0.02)
    power = np.where(t < td + m.AFTER_DAMAGE_S, 5.0, 50.0)          # standing still, but busy
    after = m.cost_of_transport_after_damage(trajectory(n, damage_at=td, power=power, x=x, yaw=yaw))
    assert after == pytest.approx(5.0 / (8.0 * m.GRAVITY * 0.02))


def test_cost_of_transport_after_damage_is_that_of_the_damaged_gait():
    """5 W at 0.02 m/s until the damage at 90 s, then 10 W at 0.01 m/s: four times the cost."""
    n, td = 3000, 90.0
    t = np.arange(n) * DT
    x = np.where(t < td, 0.02 * t, 0.02 * td + 0.01 * (t - td))
    traj = trajectory(n, damage_at=td, power=np.where(t < td, 5.0, 10.0), x=x)
    values = m.compute_metrics(traj)
    before = 5.0 / (8.0 * m.GRAVITY * 0.02)                  # W / (m g v)
    assert values['cost_of_transport_after_damage'] == pytest.approx(4 * before)
    assert before < values['cost_of_transport'] < 4 * before
    assert m.cost_of_transport_after_damage(trajectory(n, damage_at=td, power=5.0, x=np.minimum(x, 0.02 * td))) is None


@pytest.mark.parametrize('tips,after', [((50.0,), 0), ((50.0, 120.0), 1), ((95.0, 200.0, 299.0), 3), ((320.0,), 0)])
def test_falls_after_damage_count_the_falls_that_begin_in_the_3_5_min_after_it(tips, after):
    """The trunk rolls to 90 deg for 5 s at each instant of ``tips``; damage at 90 s, run of 400 s."""
    n, td = 4000, 90.0
    t = np.arange(n) * DT
    roll = np.zeros(n)
    for tip in tips:
        roll[(t >= tip) & (t < tip + 5.0)] = np.radians(90.0)
    values = m.compute_metrics(trajectory(n, damage_at=td, roll=roll))
    assert values['falls'] == len(tips)
    assert values['falls_after_damage'] == after


def test_hormone_drop_at_damage():
    n, td = 3000, 90.0
    t = np.arange(n) * DT
    hc = np.where(t < td, 0.4, 0.25)
    assert m.concentration_change_after_damage(trajectory(n, damage_at=td, H_C=hc)) == pytest.approx(-0.15)


def test_gait_metrics_of_a_side_synchronous_gait():
    """Left legs all swing in the same 20 % of a 10-step cycle, right legs half a cycle later."""
    n = 1000
    phase = np.arange(n) % 10
    cols = {}
    for leg in LEGS:
        swing = (phase < 2) if leg[0] == 'L' else ((phase >= 5) & (phase < 7))
        cols[f'contact_{leg}'] = np.where(swing, 0.0, 15.0)
    traj = trajectory(n, **cols)
    assert m.duty_factor(traj) == pytest.approx(0.8)
    assert m.side_swing_sync(traj) == pytest.approx(0.4)


def test_summary_ignores_nulls_and_uses_sample_sd():
    s = m.summarise([1.0, 3.0, None])
    assert s == {'mean': 2.0, 'sd': pytest.approx(math.sqrt(2.0)), 'n': 2, 'null': 1}
    assert m.summarise([None]) == {'mean': None, 'sd': None, 'n': 0, 'null': 1}
    assert m.summarise([2.5])['sd'] is None           # a sample SD of one run is undefined


def test_every_metric_has_a_definition_and_unit():
    for metric in m.METRICS:
        assert metric.definition and metric.unit
        assert metric.definition.endswith((')', '.')), metric.definition   # the whole sentence, not its first line


@pytest.mark.parametrize('stat,text', [
    ({'mean': 0.0548, 'sd': None, 'n': 1, 'null': 0}, '0.0548 (n=1)'),
    ({'mean': 2.0, 'sd': 1.414, 'n': 2, 'null': 1}, '2.00 ± 1.41 (n=2, 1 null)'),
    ({'mean': None, 'sd': None, 'n': 0, 'null': 3}, 'null (3/3)'),
    ({'mean': 3.7012, 'sd': 0.0021, 'n': 5, 'null': 0}, '3.701 ± 0.002'),   # the SD is not shown as 0.00
    ({'mean': 7.74, 'sd': 0.24, 'n': 10, 'null': 0}, '7.74 ± 0.24'),
    ({'mean': 356.0, 'sd': 13.0, 'n': 10, 'null': 0}, '356 ± 13'),
    ({'mean': 1.0, 'sd': 0.0, 'n': 5, 'null': 0}, '1.00 ± 0.00'),
    ({'mean': 1.0, 'sd': 1e-12, 'n': 5, 'null': 0}, '1.000000 ± 0.000000'),
])
def test_report_cell(stat, text):
    from hexapod_hormone.experiments.report import cell
    assert cell(stat) == text
