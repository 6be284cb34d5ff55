"""``hormone_node``: the gland as node ``hormone_gland`` (MODEL.md §4).

Once a step's six foot contacts have arrived (and, in lock-step, the six commands and receptor
states of the step that produced them) the gland updates and publishes ``/hormone/concentration``,
``/hormone/stimulus`` and ``/hormone/binding``. In lock-step a step where ``damage.schedule``
changes the disabled legs waits for their ``enabled`` samples (damage_hold). A backward clock jump
(simulator reset) restarts it.
"""
import math

import numpy as np
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import Bool, Float64

from ..core.cpg import ctr_premotor
from ..core.hormone import HormoneGland
from ..core.legs import LEGS
from . import interface as ifc
from .damage_hold import DamageHold
from .first_clock import FirstClock
from .entry import run
from .params import ConfigParameters

LIVE_KEYS = {'hormone.alpha', 'hormone.beta', 'hormone.gamma', 'hormone.decay_convention',
             'hormone.contact_signal', 'hormone.contact_threshold', 'hormone.stimulus_reduction'}


class HormoneNode(Node):
    """The gland node."""

    def __init__(self):
        super().__init__(ifc.GLAND_NODE)
        self.params = ConfigParameters(self, ('mechanism', 'timing', 'control_period', 'hormone.', 'damage.schedule',
                                              'cpg.mapping'),
                                       writable=LIVE_KEYS, on_change=self._on_config)
        config = self.params.config
        self.gland = HormoneGland(config.hormone, config.mechanism)
        self.lockstep = config.timing == 'lockstep'
        n = len(LEGS)
        self.contacts, self.ctr, self.receptors = np.zeros(n), np.zeros(n), np.zeros(n, dtype=bool)
        self.enabled = np.ones(n, dtype=bool)
        self.damage = DamageHold(config.damage.schedule, self.lockstep)
        self.step = None           # the control step of the next update (first_clock)
        self.settle = ifc.ResetSettle()   # samples just after a reset were sent before it
        self._clear()
        self.pubs = {name: self.create_publisher(Float64, topic, ifc.HISTORY) for name, topic in
                     (('concentration', ifc.CONCENTRATION), ('stimulus', ifc.STIMULUS), ('binding', ifc.BINDING))}
        for i, leg in enumerate(LEGS):
            self.create_subscription(Float64, ifc.leg_topic(leg, 'foot_contact'),
                                     lambda msg, i=i: self._on_contact(i, msg.data), ifc.CHAIN_IN)
            self.create_subscription(JointState, ifc.leg_topic(leg, 'joint_command'),
                                     lambda msg, i=i, leg=leg: self._on_command(i, leg, msg), ifc.CHAIN_IN)
            self.create_subscription(Bool, ifc.leg_topic(leg, 'receptor'),
                                     lambda msg, i=i: self._on_receptor(i, msg.data), ifc.CHAIN_IN)
            self.create_subscription(Bool, ifc.leg_topic(leg, 'enabled'),
                                     lambda msg, i=i: self._on_enabled(i, msg.data), ifc.LATCHED)
        self.jump = self.get_clock().create_jump_callback(ifc.BACKWARD_JUMP, post_callback=self._on_time_jump)
        self.first_clock = FirstClock(self, config.control_period, self._on_first_step)
        if self.damage.entries:  # ends a hold that no enabled sample ends (sim time stands still then)
            self.create_timer(0.25, self._end_damage_hold, clock=Clock(clock_type=ClockType.STEADY_TIME))

    def _clear(self):
        """Forget which inputs are fresh; ``commanded`` is False until a first command arrives."""
        self.fresh_contact = set()
        self.fresh_command = set()
        self.fresh_receptor = set()
        self.commanded = False

    def _on_config(self, config, changed):
        self.gland.config = config.hormone

    def _on_time_jump(self, jump):
        self.gland.reset()
        self.damage.reset()
        self._clear()
        self.settle.start()
        self.step = ifc.clock_step(self, self.params.config.control_period)

    def _on_contact(self, i, value):
        if self.settle.active():
            return
        if not math.isfinite(value):
            self.get_logger().warn(f'ignored non-finite foot_contact of {LEGS[i]}: {value}',
                                   throttle_duration_sec=1.0)
            return
        self.contacts[i] = value
        self.fresh_contact.add(i)
        self._maybe_update()

    def _on_command(self, i, leg, msg):
        if self.settle.active():
            return
        try:
            angle = ifc.parse_command(leg, msg)[1]
        except ValueError as exc:
            self.get_logger().warn(f'ignored malformed joint_command of {leg}: {exc}')
            return
        if not self._for_this_step(leg, msg.header.stamp):
            return
        self.ctr[i] = ctr_premotor(angle, self.params.config.cpg.mapping)   # as core.controller does
        self.fresh_command.add(i)
        self.commanded = True
        self._maybe_update()

    def _for_this_step(self, leg, stamp):
        """In lock-step, whether a command is stamped for the step whose contacts this update
        waits for (the step before ``step``) or a later one, as the simulator keeps it: one stamped
        earlier, or not on a step, is another publisher's and is dropped with a warning, so that it
        cannot stand in for the CPG's command in the stimulus H_G (MODEL.md §4)."""
        dt = self.params.config.control_period
        if not self.lockstep or self.step is None or ifc.command_offset(stamp, self.step - 1, dt) is not None:
            return True
        self.get_logger().warn(f'ignored joint_command of {leg} stamped {ifc.seconds(stamp):.3f} s: '
                               f'the gland waits for the commands of t = {(self.step - 1) * dt:.3f} s',
                               throttle_duration_sec=1.0)
        return False

    def _on_receptor(self, i, bound):
        if self.settle.active():
            return
        self.receptors[i] = bound
        self.fresh_receptor.add(i)
        self._maybe_update()

    def _on_enabled(self, i, enabled):
        self.enabled[i] = enabled
        self._end_damage_hold()

    def _disabled(self):
        return [leg for leg, on in zip(LEGS, self.enabled) if not on]

    def _end_damage_hold(self):
        if self.damage.release(self._disabled(), self.get_logger()):
            self._maybe_update()

    def _on_first_step(self):
        if self.step is None:
            self.step = self.first_clock.index
        self._maybe_update()

    def _maybe_update(self):
        if not self.first_clock.open:
            self.first_clock.sample()
            return
        n = len(LEGS)
        if len(self.fresh_contact) < n:
            return
        complete = len(self.fresh_command) == n and len(self.fresh_receptor) == n
        if self.lockstep and self.commanded and not complete:
            return  # this step's contacts arrived before the commands that produced them
        if self.damage.holding or self.damage.due(self.step * self.params.config.control_period,
                                                  self._disabled()):
            return
        commands = self.ctr.copy() if self.commanded else None
        receptors = self.receptors.copy() if self.commanded else None
        self.gland.update(self.contacts, commands, receptors, self.enabled)
        self.step += 1
        self.fresh_contact.clear()
        self.fresh_command.clear()
        self.fresh_receptor.clear()
        for name in ('concentration', 'stimulus', 'binding'):  # the CPGs wait for the first
            self.pubs[name].publish(Float64(data=float(getattr(self.gland, name))))


def main(args=None):
    return run(HormoneNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
