"""Per-run metrics of a recorded closed-loop trajectory (the report's definitions, paper §IV / MODEL.md §7).

Each metric is one function of a :class:`Trajectory` with its definition in its docstring; the
report copies the first docstring paragraph. Units are those of :data:`METRICS`. Angles in the CSV are
radians (SI); the metrics report degrees, and the CoM height in centimetres like the paper.
"""
import math
from dataclasses import dataclass

import numpy as np

from ..core.legs import LEGS
from .closed_loop import COLUMNS

GRAVITY = 9.81                 # m/s^2
STANCE_THRESHOLD_N = 2.0       # a foot is in stance when its contact force is above this (N)
FALL_TILT_DEG = 60.0           # trunk tilted past this from upright counts as a fall
FALL_RECOVER_TILT_DEG = 30.0   # ... and a next fall counts only once the trunk was back within this
RATE_WINDOW_S = 10.0           # the recovery test averages heading rate and speed over this window
RECOVERY_HOLD_S = 10.0         # ... and must stay within the thresholds for this long
RECOVERY_HEADING_RATE_DEG_S = 0.5   # recovered: |heading rate| at most this (deg/s)
RECOVERY_SPEED_FRACTION = 0.5       # recovered: forward speed at least this fraction of the speed before
HORMONE_WINDOW_S = 30.0        # H_C before/after damage is averaged over this long
AFTER_DAMAGE_S = 210.0         # heading drift and speed after damage: the paper's 3.5 min after it


@dataclass(frozen=True)
class Trajectory:
    """The columns of one run (:data:`COLUMNS`) as arrays, plus what the metrics need besides.

    ``power[k]`` is the joint power (W) while targets k were applied; ``damage_at`` is the damage
    instant (s) or None.
    """

    data: np.ndarray               # (n, len(COLUMNS))
    control_period: float
    mass: float = float('nan')
    power: np.ndarray = None
    damage_at: float = None

    @classmethod
    def from_recording(cls, recording, damage_at=None):
        return cls(recording.array(), recording.control_period, recording.mass,
                   np.asarray(recording.power, dtype=float), damage_at)

    def col(self, name):
        return self.data[:, COLUMNS.index(name)]

    def legs(self, name):
        """(n, 6) array of the per-leg column ``name`` (``MI``, ``contact``, ...) in leg order."""
        return np.stack([self.col(f'{name}_{leg}') for leg in LEGS], axis=1)

    @property
    def t(self):
        return self.col('t')

    def damage_index(self):
        """Index of the first row at or after the damage instant."""
        return int(np.searchsorted(self.t, self.damage_at - 1e-9))


def _interval_speed(traj, start, stop):
    """Mean forward speed (m/s) from row ``start`` to row ``stop`` (exclusive end row stop-1)."""
    x, t = traj.col('x'), traj.t
    stop = min(stop, len(x)) - 1
    if stop <= start:
        return None
    return float((x[stop] - x[start]) / (t[stop] - t[start]))


def _yaw_deg(traj):
    return np.degrees(np.unwrap(traj.col('yaw')))


def distance_x(traj):
    """Distance along X: x at the end minus x at the start (m), the paper's walking distance."""
    x = traj.col('x')
    return float(x[-1] - x[0])


def path_length(traj):
    """Path length: sum of the XY displacements of the trunk between control steps (m)."""
    return float(np.hypot(np.diff(traj.col('x')), np.diff(traj.col('y'))).sum())


def forward_speed(traj):
    """Mean forward speed: distance along X divided by the elapsed time (m/s)."""
    return _interval_speed(traj, 0, len(traj.data))


def com_height_mean(traj):
    """CoM height: mean trunk-centre height z over the run (cm).

    z is the recorded ``z``, the World's ``position`` of the trunk centre (not the whole-body CoM,
    not PyBullet's base-link inertial frame): MODEL.md §8 found the paper's 4.2-4.4 cm matches it.
    """
    return float(100.0 * traj.col('z').mean())


def com_height_sd(traj):
    """CoM height SD: standard deviation over time of the trunk-centre height z (cm); heave."""
    return float(100.0 * traj.col('z').std())


def roll_sd(traj):
    """Roll SD: standard deviation over time of the trunk roll angle (deg)."""
    return float(np.degrees(traj.col('roll').std()))


def pitch_sd(traj):
    """Pitch SD: standard deviation over time of the trunk pitch angle (deg)."""
    return float(np.degrees(traj.col('pitch').std()))


def heading_drift(traj):
    """Heading drift: total change of the unwrapped yaw from start to end (deg, + = left turn)."""
    yaw = _yaw_deg(traj)
    return float(yaw[-1] - yaw[0])


def lateral_drift(traj):
    """Lateral drift: y at the end minus y at the start (m, + = left)."""
    y = traj.col('y')
    return float(y[-1] - y[0])


def _cost_of_transport(traj, start, stop):
    """Energy of the steps from row ``start`` to row ``stop`` over m * g * the X distance between
    those rows; None without power or if that distance is not positive."""
    x = traj.col('x')
    if traj.power is None or stop > len(traj.power) or stop <= start or x[stop] - x[start] <= 0:
        return None
    energy = float(np.sum(traj.power[start:stop]) * traj.control_period)
    return energy / (traj.mass * GRAVITY * float(x[stop] - x[start]))


def cost_of_transport(traj):
    """Cost of transport: sum_k |tau*omega|_k * dt / (m * g * distance along X); null if distance <= 0.

    Joint power summed over all joints and averaged over the control step (World's ``power``), m the
    robot's total mass. The energy is that of the n-1 steps between the first and the last recorded
    row, over which the distance is measured.
    """
    return _cost_of_transport(traj, 0, len(traj.data) - 1)


def _fall_onsets(traj):
    """Row indices where a fall (see falls) begins."""
    tilt = np.degrees(np.arccos(np.clip(np.cos(traj.col('roll')) * np.cos(traj.col('pitch')), -1, 1)))
    onsets, down = [], False
    for k, angle in enumerate(tilt.tolist()):
        if not down and angle > FALL_TILT_DEG:
            onsets.append(k)
            down = True
        elif down and angle <= FALL_RECOVER_TILT_DEG:
            down = False
    return onsets


def falls(traj):
    """Falls: times the trunk tilt (angle of its up axis from vertical) goes past FALL_TILT_DEG, each
    counted once until the tilt is back within FALL_RECOVER_TILT_DEG (count)."""
    return len(_fall_onsets(traj))


def frequency_input_mean(traj):
    """Mean MI: frequency input averaged over all six legs (disabled ones included) and the run (-)."""
    return float(traj.legs('MI').mean())


def concentration_mean(traj):
    """Mean H_C: hormone concentration averaged over the run (-)."""
    return float(traj.col('H_C').mean())


def duty_factor(traj):
    """Duty factor: fraction of time the enabled feet are in stance (contact > STANCE_THRESHOLD_N)."""
    stance = traj.legs('contact') > STANCE_THRESHOLD_N
    enabled = traj.legs('enabled') > 0.5
    return float(stance[enabled].mean()) if enabled.any() else None


def side_swing_sync(traj):
    """Same-side swing: fraction of control steps in which every enabled leg of one side (>= 2) swings.

    Swing = contact <= STANCE_THRESHOLD_N. High when a side's legs lift together (AHM, paper Fig. 6A).
    """
    swing = traj.legs('contact') <= STANCE_THRESHOLD_N
    enabled = traj.legs('enabled') > 0.5
    together = np.zeros(len(swing), dtype=bool)
    for side in ('L', 'R'):
        idx = [i for i, leg in enumerate(LEGS) if leg[0] == side]
        en = enabled[:, idx]
        all_swing = np.all(swing[:, idx] | ~en, axis=1) & (en.sum(axis=1) >= 2)
        together |= all_swing
    return float(together.mean())


def _after_damage_end(traj):
    """Index of the last row of the AFTER_DAMAGE_S after the damage instant (or of the run's last row)."""
    return min(int(np.searchsorted(traj.t, traj.damage_at + AFTER_DAMAGE_S + 1e-9)), len(traj.data)) - 1


def heading_drift_after_damage(traj):
    """Heading drift after damage: unwrapped yaw change over the AFTER_DAMAGE_S after the damage
    instant, or to the end if sooner (deg)."""
    yaw = _yaw_deg(traj)
    return float(yaw[_after_damage_end(traj)] - yaw[traj.damage_index()])


def speed_before_damage(traj):
    """Speed before damage: X distance from the start to the damage instant over that time (m/s)."""
    return _interval_speed(traj, 0, traj.damage_index() + 1)


def speed_after_damage(traj):
    """Speed after damage: X distance over the AFTER_DAMAGE_S after the damage instant (or to the end
    if sooner) over that time (m/s)."""
    return _interval_speed(traj, traj.damage_index(), _after_damage_end(traj) + 1)


def cost_of_transport_after_damage(traj):
    """Cost of transport after damage: as cost of transport, over the steps and the X distance from
    the damage instant to the end of the AFTER_DAMAGE_S after it (or of the run); null if that
    distance is <= 0 (-)."""
    return _cost_of_transport(traj, traj.damage_index(), _after_damage_end(traj))


def falls_after_damage(traj):
    """Falls after damage: falls (as counted for falls) that begin at or after the damage instant and
    no later than AFTER_DAMAGE_S after it (count)."""
    first, last = traj.damage_index(), _after_damage_end(traj)
    return sum(first <= k <= last for k in _fall_onsets(traj))


def _recovery(traj):
    """(time from the damage instant to recovery in s, or None; whether the run tells: False if it
    ends within RATE_WINDOW_S/2 + RECOVERY_HOLD_S of the damage instant)."""
    dt = traj.control_period
    w = max(2, 2 * int(round(RATE_WINDOW_S / dt / 2)))       # even: a window centred on a row
    hold = max(1, int(round(RECOVERY_HOLD_S / dt)))
    yaw, x = _yaw_deg(traj), traj.col('x')
    n, k0 = len(x), traj.damage_index()
    if n - 1 - k0 < max(w // 2 + hold, w):
        return None, False
    centres = np.arange(k0, n - w // 2)
    starts = np.maximum(centres - w // 2, k0)       # no window reaches back before the damage
    rate = (yaw[starts + w] - yaw[starts]) / (w * dt)
    speed = (x[starts + w] - x[starts]) / (w * dt)
    before = speed_before_damage(traj)
    floor = RECOVERY_SPEED_FRACTION * max(before or 0.0, 0.0)
    ok = ((np.abs(rate) <= RECOVERY_HEADING_RATE_DEG_S) & (speed >= floor)).tolist()
    run = 0
    for i, good in enumerate(ok):                    # row k0 + i
        run = run + 1 if good else 0
        if run > hold:                               # ok on rows [s, s + hold], s = k0 + i - hold
            return float(traj.t[k0 + i - hold] - traj.damage_at), True
    return None, True


def adaptation_time(traj):
    """Adaptation time: from damage until |heading rate| <= RECOVERY_HEADING_RATE_DEG_S and forward
    speed >= RECOVERY_SPEED_FRACTION x the speed before damage hold for RECOVERY_HOLD_S, both averaged
    over the RATE_WINDOW_S centred on each instant but never reaching back before the damage (s); null if not
    recovered or too soon to tell (see recovered).

    The robot has recovered at the first s >= damage instant such that for every t in
    [s, s + RECOVERY_HOLD_S] |heading rate(t)| <= RECOVERY_HEADING_RATE_DEG_S and speed(t) >=
    RECOVERY_SPEED_FRACTION x speed before damage (>= 0 if that speed is not positive), where
    heading rate and speed at t are averaged over [t - RATE_WINDOW_S/2, t + RATE_WINDOW_S/2], or,
    for t within RATE_WINDOW_S/2 of the damage instant, over the RATE_WINDOW_S from it (no average
    reaches back before the damage). A centred window dates a step change of heading or speed at
    the step itself; one that looks ahead dates it up to a window early.
    """
    return _recovery(traj)[0]


def recovered(traj):
    """Recovered: 1 if there is an adaptation time, 0 if not recovered by the end of the run, null if
    the run ends less than RATE_WINDOW_S/2 + RECOVERY_HOLD_S after the damage instant (too soon to tell) (-)."""
    time, tells = _recovery(traj)
    return None if not tells else float(time is not None)


def concentration_change_after_damage(traj):
    """H_C change at damage: mean H_C over HORMONE_WINDOW_S after damage minus the mean over
    HORMONE_WINDOW_S before it; each window is cut at the start or end of the run (-)."""
    k = traj.damage_index()
    w = max(1, int(round(HORMONE_WINDOW_S / traj.control_period)))
    hc = traj.col('H_C')
    before, after = hc[max(0, k - w):k], hc[k:k + w]
    if len(before) == 0 or len(after) == 0:
        return None
    return float(after.mean() - before.mean())


@dataclass(frozen=True)
class Metric:
    """A named metric: its function, unit, whether it needs a damage instant, and its report label."""

    name: str
    function: object
    unit: str
    label: str
    after_damage: bool = False

    @property
    def definition(self):
        """The first paragraph of the function's docstring, on one line."""
        return ' '.join(self.function.__doc__.strip().split('\n\n')[0].split())


METRICS = (
    Metric('distance_x', distance_x, 'm', 'distance X'),
    Metric('path_length', path_length, 'm', 'path length'),
    Metric('forward_speed', forward_speed, 'm/s', 'forward speed'),
    Metric('com_height_mean', com_height_mean, 'cm', 'CoM height'),
    Metric('com_height_sd', com_height_sd, 'cm', 'CoM height SD'),
    Metric('roll_sd', roll_sd, 'deg', 'roll SD'),
    Metric('pitch_sd', pitch_sd, 'deg', 'pitch SD'),
    Metric('heading_drift', heading_drift, 'deg', 'heading drift'),
    Metric('lateral_drift', lateral_drift, 'm', 'lateral drift'),
    Metric('cost_of_transport', cost_of_transport, '-', 'cost of transport'),
    Metric('falls', falls, 'count', 'falls'),
    Metric('frequency_input_mean', frequency_input_mean, '-', 'mean MI'),
    Metric('concentration_mean', concentration_mean, '-', 'mean H_C'),
    Metric('duty_factor', duty_factor, '-', 'duty factor'),
    Metric('side_swing_sync', side_swing_sync, '-', 'same-side swing'),
    Metric('heading_drift_after_damage', heading_drift_after_damage, 'deg', 'heading drift after damage', True),
    Metric('speed_before_damage', speed_before_damage, 'm/s', 'speed before damage', True),
    Metric('speed_after_damage', speed_after_damage, 'm/s', 'speed after damage', True),
    Metric('cost_of_transport_after_damage', cost_of_transport_after_damage, '-',
           'cost of transport after damage', True),
    Metric('falls_after_damage', falls_after_damage, 'count', 'falls after damage', True),
    Metric('adaptation_time', adaptation_time, 's', 'adaptation time', True),
    Metric('recovered', recovered, '-', 'recovered', True),
    Metric('concentration_change_after_damage', concentration_change_after_damage, '-',
           'H_C change at damage', True),
)

# What the paper reports (MODEL.md §7): (scenario, mechanism, metric) -> (mean, SD), for 5-min runs.
PAPER_DURATION = 300.0
PAPER = {
    ('walk', 'ahm', 'distance_x'): (2.34, 0.01),
    ('walk', 'iahm', 'distance_x'): (7.74, 0.24),
    ('walk', 'ahm', 'com_height_mean'): (4.22, 0.13),
    ('walk', 'iahm', 'com_height_mean'): (4.40, 0.08),
}


def compute_metrics(traj):
    """All metrics of one run as ``{name: value}``; after-damage metrics only when there is damage.

    Non-finite values are reported as None (JSON null).
    """
    values = {}
    for metric in METRICS:
        if metric.after_damage and traj.damage_at is None:
            continue
        value = metric.function(traj)
        if value is not None and not math.isfinite(value):
            value = None
        values[metric.name] = value
    return values


def summarise(values):
    """Mean and sample SD (ddof 1; null for a single run, where it is undefined) over runs, ignoring
    nulls; counts the nulls."""
    present = [v for v in values if v is not None]
    out = {'mean': None, 'sd': None, 'n': len(present), 'null': len(values) - len(present)}
    if present:
        arr = np.asarray(present, dtype=float)
        out['mean'] = float(arr.mean())
        out['sd'] = float(arr.std(ddof=1)) if len(arr) > 1 else None
    return out
