"""The first step of a chain node that may start mid-run (CPG nodes, the gland).

Such a node gets the latched chain samples on joining, possibly before its first ``/clock``
message (its node clock then still reads 0), and possibly as a burst of older samples replayed
from the writers' history. So it takes nothing until it knows the step from its first ``/clock``
message and no chain sample has arrived for ``SETTLE_S``; then it acts once, on the newest sample.
"""
import time

from rclpy.clock import Clock as RclClock
from rclpy.clock import ClockType
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock

from . import interface as ifc

SETTLE_S = 0.05   # s: a replay burst arrives back to back; the real-time chain runs at 10 Hz


class FirstClock:
    """``index``: the control step of the first ``/clock`` message; ``open`` once the node may act."""

    def __init__(self, node, control_period, on_open):
        self.node = node
        self.control_period = control_period
        self.on_open = on_open
        self.index = None
        self.open = False
        self.last_sample = None
        self.subscription = node.create_subscription(
            Clock, ifc.CLOCK, self._on_clock, QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE))
        self.timer = node.create_timer(SETTLE_S / 2, self._check, clock=RclClock(clock_type=ClockType.STEADY_TIME))

    def sample(self):
        """A chain sample arrived while closed."""
        self.last_sample = time.monotonic()

    def _on_clock(self, msg):
        if self.index is None:
            self.index = round(ifc.seconds(msg.clock) / self.control_period)

    def _check(self):
        if self.open or self.index is None or self.last_sample is None \
                or time.monotonic() - self.last_sample < SETTLE_S:
            return
        self.open = True
        self.timer.cancel()
        self.node.destroy_subscription(self.subscription)
        self.on_open()
