"""``recorder``: writes a graph run's record (the experiment runner's CSV columns) and shows one
live status line. Used by ``scripts/launch.sh``; any observer can run it alongside a graph.

Every per-step topic (odometry, foot contacts, H_C / H_G / H_R, each leg's MI and receptor) carries
one sample per control step, so the recorder queues each topic and writes row k from the k-th
sample of every queue: exact in lock-step however far the recorder lags or however late it matched
a publisher (the writers keep 1000 samples of history). In real-time mode, where a topic can skip
a step, rows are written from the latest values once the odometry is MAX_LAG rows ahead; in
lock-step the rows wait, and a warning names the topics they wait for. In lock-step the rows also
wait for a first ``enabled`` sample of every leg (the damage injector publishes them, latched, when
it starts): until the recorder has matched the injector it cannot know of a change (seen: a
recorder that matched the injector only after the scheduled damage wrote every row enabled). An
``enabled`` change applies from the row of the recorder's sim time when it arrives (a service call
lands on the step the simulator was in): its /clock, or its newest odometry if that is later. In
lock-step, a change that ``damage.schedule`` makes lands on its scheduled row: the simulator holds
that step until the change is applied, but the injector's sample may overtake the simulator's
``/clock`` of that step on its way here (the recorder's clock then still reads the step before),
and so does a leg's first sample when it is already the scheduled change (the recorder matched the
injector after the damage, and its clock may not have a /clock sample yet: seen as a record
disabled from t = 0). The file is flushed every row, so an interrupted run keeps every step
recorded so far.
"""
import argparse
import bisect
import csv
import math
import sys
import time
from collections import deque

import rclpy
from nav_msgs.msg import Odometry
from rclpy.node import Node
from std_msgs.msg import Bool, Float64

from ..core.config import parse_schedule
from ..core.geometry import quaternion_to_rpy
from ..core.legs import LEGS
from ..core.record import COLUMNS, make_row
from . import interface as ifc
from .entry import run
from .params import ConfigParameters, StartupError

HORMONE = (('concentration', ifc.CONCENTRATION), ('stimulus', ifc.STIMULUS), ('binding', ifc.BINDING))
PER_LEG = (('frequency_input', Float64), ('foot_contact', Float64), ('receptor', Bool))
MAX_LAG = 50   # rows of odometry ahead of another topic before falling back to latest values
RTF_WINDOW_S = 5.0   # the status line's real-time factor is measured over this much wall time


def unheard(heard):
    """The legs (LEGS order) whose index is not in ``heard``."""
    return [leg for i, leg in enumerate(LEGS) if i not in heard]


def makes(schedule, k, leg, enabled):
    """Whether entry ``k`` of ``schedule`` ((step, disabled legs), in order) changes ``leg`` to ``enabled``."""
    before = schedule[k - 1][1] if k else set()
    return (leg not in schedule[k][1]) == enabled and (leg not in before) != enabled


class Recorder(Node):
    """Subscribes to the graph's outputs and writes one CSV row per control step."""

    def __init__(self, path, duration):
        super().__init__('hexapod_recorder')
        self.params = ConfigParameters(self, ('timing', 'control_period', 'damage.schedule'))
        self.lockstep = self.params.config.timing == 'lockstep'
        self.dt = self.params.config.control_period
        schedule = parse_schedule(self.params.config.damage.schedule)
        self.schedule = [(round(t / self.dt), set(legs)) for t, legs in schedule]   # (step, disabled legs)
        self.duration = duration
        try:
            self.file = open(path, 'w', newline='')
        except OSError as exc:
            raise StartupError(f'cannot write --out {path}: {exc.strerror or exc}') from None
        self.writer = csv.writer(self.file, lineterminator='\n')   # as the runner's CSV (csv's default is CRLF)
        self.writer.writerow(COLUMNS)
        self.file.flush()
        self.keys = ['odom', *(name for name, _ in HORMONE),
                     *(f'{name}_{leg}' for leg in LEGS for name, _ in PER_LEG)]
        self.queues = {key: deque() for key in self.keys}
        self.latest = {key: 0.0 for key in self.keys}
        self.enabled = [True] * len(LEGS)
        self.heard = set()              # legs with an enabled sample
        self.changes = []               # (first row's step, arrival number, leg index, enabled), sorted
        self.arrivals = 0
        self.odom_step = 0              # the step of the newest odometry sample
        self.last_status = 0.0
        self.rates = deque()            # (wall s, sim s) of the status lines of the last RTF_WINDOW_S
        self.done = False
        self.create_subscription(Odometry, ifc.ODOM, lambda m: self._on_sample('odom', self._state(m)),
                                 ifc.OBSERVER)
        for name, topic in HORMONE:
            self._subscribe(Float64, topic, name)
        for i, leg in enumerate(LEGS):
            for name, kind in PER_LEG:
                self._subscribe(kind, ifc.leg_topic(leg, name), f'{name}_{leg}')
            self.create_subscription(Bool, ifc.leg_topic(leg, 'enabled'),
                                     lambda m, i=i: self._on_enabled(i, m.data), ifc.LATCHED)
        self.get_logger().info(f'recording to {path} ' + (f'until t = {duration:g} s' if duration else 'until stopped'))

    def _on_enabled(self, i, enabled):
        # where the simulator is: its /clock, or the newest odometry if that is later (a recorder
        # whose /clock subscription matched late reads 0 while the odometry has come)
        row = max(ifc.clock_step(self, self.dt), self.odom_step)
        late = i not in self.heard and enabled != self.enabled[i]   # a leg's first sample, a change already
        # kept in row order: a scheduled change placed back on its step must not wait behind a
        # latched sample of another leg that arrived before it for a later row
        bisect.insort(self.changes, (self._scheduled_row(LEGS[i], enabled, row, late), self.arrivals, i, enabled))
        self.arrivals += 1
        self.heard.add(i)
        self._drain()

    def _scheduled_row(self, leg, enabled, row, late=False):
        """The step of the schedule entry that made this change (lock-step, the newest entry due by
        ``row + 1`` if it changes ``leg`` to ``enabled``), else ``row``. A ``late`` change (the
        first sample of the leg, latched, already a change: the recorder matched the injector after
        it) that no due entry makes takes the next entry that makes it: the recorder's clock lags
        the damage (it may have no /clock sample yet, and reads 0)."""
        if not self.lockstep:
            return row
        makers = [k for k in range(len(self.schedule)) if makes(self.schedule, k, leg, enabled)]
        due = [k for k, (step, _) in enumerate(self.schedule) if step <= row + 1]
        if due and due[-1] in makers:
            return self.schedule[due[-1]][0]
        ahead = [k for k in makers if not due or k > due[-1]]
        return self.schedule[ahead[0]][0] if late and ahead else row

    def _subscribe(self, kind, topic, key):
        self.create_subscription(kind, topic, lambda m: self._on_value(key, float(m.data)), ifc.OBSERVER)

    def _on_value(self, key, value):
        if math.isfinite(value):    # a non-finite sample is not the graph's (the chain nodes drop it too)
            self._on_sample(key, value)

    @staticmethod
    def _state(msg):
        p, q = msg.pose.pose.position, msg.pose.pose.orientation
        t = ifc.seconds(msg.header.stamp)
        return t, (p.x, p.y, p.z), quaternion_to_rpy((q.x, q.y, q.z, q.w))

    def _on_sample(self, key, value):
        if self.done:   # past --duration: take nothing more, so that a backlog drains at once and
            return      # the spin loop, which looks at ``done`` between slices, ends the run
        self.queues[key].append(value)
        if key == 'odom':
            self.odom_step = round(value[0] / self.dt)
        self._drain()

    def _drain(self, flush=False):
        """Write every row whose samples have all arrived, in lock-step once every leg's ``enabled``
        has been heard too (or, when lagging in real time or flushing, the rows that have their
        odometry, with the latest values of the other topics)."""
        odom = self.queues['odom']
        heard = len(self.heard) == len(LEGS) or not self.lockstep
        while odom and not self.done and ((heard and all(self.queues.values())) or flush
                                          or (not self.lockstep and len(odom) > MAX_LAG)):
            for key, queue in self.queues.items():
                if queue:
                    self.latest[key] = queue.popleft()
            self._write()
        if self.lockstep and not self.done and len(odom) > MAX_LAG:
            silent = [key for key, queue in self.queues.items() if not queue]
            silent += [f'enabled_{leg}' for leg in unheard(self.heard)]
            self.get_logger().warn(f'{len(odom)} rows wait for samples of {", ".join(silent)} (no publisher '
                                   'matched yet?); they are written once those arrive or when the recorder stops',
                                   throttle_duration_sec=5.0)

    def _write(self):
        (t, position, rpy), v = self.latest['odom'], self.latest
        if self.duration is not None and t >= self.duration - 1e-9:   # rows t < duration, as the runner's CSV
            self.done = True
            self._status(t, position, rpy)
            return
        step = round(t / self.dt)       # the row's own step (not a count of rows written)
        while self.changes and self.changes[0][0] <= step:
            _, _, i, enabled = self.changes.pop(0)
            self.enabled[i] = enabled
        per_leg = {name: [v[f'{name}_{leg}'] for leg in LEGS] for name, _ in PER_LEG}
        self.writer.writerow(make_row(t, position, rpy, v['concentration'], v['stimulus'], v['binding'],
                                      per_leg['frequency_input'], per_leg['foot_contact'], per_leg['receptor'],
                                      self.enabled))
        self.file.flush()
        now = time.monotonic()
        if now - self.last_status >= 0.5:
            self.last_status = now
            self._status(t, position, rpy)

    def _status(self, t, position, rpy):
        rtf = self._real_time_factor(time.monotonic(), t)
        disabled = ','.join(leg for leg, on in zip(LEGS, self.enabled) if not on) or 'none'
        sys.stderr.write(f'\rt {t:7.1f} s  RTF {rtf:5.1f}  x {position[0]:+6.2f} m  heading '
                         f'{math.degrees(rpy[2]):+7.1f} deg  H_C {self.latest["concentration"]:.3f}  '
                         f'disabled {disabled:<12}')
        sys.stderr.flush()

    def _real_time_factor(self, wall, t):
        """Sim s per wall s over the last RTF_WINDOW_S of rows (0 until two rows; a reset, where
        sim time goes back, starts over)."""
        if self.rates and t < self.rates[-1][1]:
            self.rates.clear()
        self.rates.append((wall, t))
        while wall - self.rates[0][0] > RTF_WINDOW_S:
            self.rates.popleft()
        span = wall - self.rates[0][0]
        return (t - self.rates[0][1]) / span if span > 0 else 0.0

    def destroy_node(self):
        if not self.done:
            legs = unheard(self.heard)
            if self.lockstep and legs and self.queues['odom']:
                self.get_logger().warn(f'{len(self.queues["odom"])} rows written at the stop without an enabled '
                                       f'sample of {", ".join(legs)} (no damage injector matched): they record '
                                       'those legs as enabled')
            self._drain(flush=True)
        self.file.close()
        sys.stderr.write('\n')
        return super().destroy_node()


def main(args=None):
    parser = argparse.ArgumentParser(description='Record a hexapod_hormone graph run to CSV.')
    parser.add_argument('--out', required=True, help='CSV file to write')
    parser.add_argument('--duration', type=float, default=None,
                        help="end at this sim time (s): the rows t < duration, as in the runner's CSV")
    argv = rclpy.utilities.remove_ros_args(args if args is not None else sys.argv)[1:]
    options = parser.parse_args(argv)
    if options.duration is not None and not options.duration > 0:
        parser.error('--duration must be > 0')
    return run(lambda: Recorder(options.out, options.duration), args, done=lambda node: node.done)


if __name__ == '__main__':
    raise SystemExit(main())
