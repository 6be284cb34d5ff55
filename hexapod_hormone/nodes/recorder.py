"""``recorder``: writes a graph run's record (the experiment runner's CSV columns) and shows one
live status line. Used by ``scripts/launch.sh``; any observer can run it alongside a graph.

A row is written per control step when that step's odometry arrives: it holds the state at the
previous odometry stamp with the latest hormone, MI, contact, receptor and enabled values. The
file is flushed every row, so an interrupted run keeps every step recorded so far.
"""
import argparse
import csv
import math
import sys
import time

import numpy as np
import rclpy
from nav_msgs.msg import Odometry
from rclpy.node import Node
from std_msgs.msg import Bool, Float64

from ..core.geometry import quaternion_to_rpy
from ..core.legs import LEGS
from ..core.record import COLUMNS, make_row
from . import interface as ifc
from .entry import run


class Recorder(Node):
    """Subscribes to the graph's outputs and writes one CSV row per control step."""

    def __init__(self, path, duration):
        super().__init__('hexapod_recorder')
        self.duration = duration
        self.file = open(path, 'w', newline='')
        self.writer = csv.writer(self.file)
        self.writer.writerow(COLUMNS)
        self.file.flush()
        n = len(LEGS)
        self.hormone = {'concentration': 0.0, 'stimulus': 0.0, 'binding': 0.0}
        self.mi, self.contacts = np.zeros(n), np.zeros(n)
        self.receptors, self.enabled = np.zeros(n, dtype=bool), np.ones(n, dtype=bool)
        self.state = None
        self.started = time.monotonic()
        self.last_status = 0.0
        self.done = False
        self.create_subscription(Odometry, ifc.ODOM, self._on_odom, ifc.STREAM)
        for name, topic in (('concentration', ifc.CONCENTRATION), ('stimulus', ifc.STIMULUS),
                            ('binding', ifc.BINDING)):
            self.create_subscription(Float64, topic, lambda m, name=name: self.hormone.__setitem__(name, m.data),
                                     ifc.LATCHED)
        for i, leg in enumerate(LEGS):
            for name, kind, array in (('frequency_input', Float64, self.mi), ('foot_contact', Float64, self.contacts),
                                      ('receptor', Bool, self.receptors), ('enabled', Bool, self.enabled)):
                self.create_subscription(kind, ifc.leg_topic(leg, name),
                                         lambda m, a=array, i=i: a.__setitem__(i, m.data), ifc.LATCHED)

    def _on_odom(self, msg):
        if self.state is not None:
            self._write(*self.state)
        p, q = msg.pose.pose.position, msg.pose.pose.orientation
        t = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
        self.state = (t, (p.x, p.y, p.z), quaternion_to_rpy((q.x, q.y, q.z, q.w)))
        if self.duration is not None and t >= self.duration - 1e-9:
            self.done = True

    def _write(self, t, position, rpy):
        h = self.hormone
        self.writer.writerow(make_row(t, position, rpy, h['concentration'], h['stimulus'], h['binding'],
                                      self.mi, self.contacts, self.receptors, self.enabled))
        self.file.flush()
        now = time.monotonic()
        if now - self.last_status >= 0.5:
            self.last_status = now
            self._status(t, position, rpy)

    def _status(self, t, position, rpy):
        rtf = t / max(time.monotonic() - self.started, 1e-9)
        disabled = ','.join(leg for leg, on in zip(LEGS, self.enabled) if not on) or 'none'
        sys.stderr.write(f'\rt {t:7.1f} s  RTF {rtf:5.1f}  x {position[0]:+6.2f} m  heading '
                         f'{math.degrees(rpy[2]):+7.1f} deg  H_C {self.hormone["concentration"]:.3f}  '
                         f'disabled {disabled:<12}')
        sys.stderr.flush()

    def destroy_node(self):
        if self.state is not None:
            self._write(*self.state)
        self.file.close()
        sys.stderr.write('\n')
        return super().destroy_node()


def main(args=None):
    parser = argparse.ArgumentParser(description='Record a hexapod_hormone graph run to CSV.')
    parser.add_argument('--out', required=True, help='CSV file to write')
    parser.add_argument('--duration', type=float, default=None, help='stop at this sim time (s)')
    argv = rclpy.utilities.remove_ros_args(args if args is not None else sys.argv)[1:]
    options = parser.parse_args(argv)
    if options.duration is not None and not options.duration > 0:
        parser.error('--duration must be > 0')

    return run(lambda: Recorder(options.out, options.duration), args, done=lambda node: node.done)

if __name__ == '__main__':
    raise SystemExit(main())
