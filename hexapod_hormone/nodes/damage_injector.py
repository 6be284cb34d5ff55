"""``damage_injector``: disable and restore legs, now (services) or on a timed schedule.

Publishes the latched ``/hexapod/<LEG>/enabled`` that the simulator and the gland follow.
``damage.schedule`` ("90:R2,L3") sets the disabled legs at those sim times; a service call
changes the current set at once. ``damage.schedule`` and ``damage.mode`` are shared with the
simulator and the gland through the parameters file and fixed for the run (in lock-step they
hold a scheduled step until this node has applied its damage). A simulator reset (``/clock`` going
back) restores every leg and re-arms the schedule, as the in-process runner's reset does.
"""
from rclpy.node import Node
from rosgraph_msgs.msg import Clock as ClockMsg
from std_msgs.msg import Bool
from std_srvs.srv import SetBool, Trigger

from ..core.config import parse_schedule
from ..core.legs import LEGS
from . import interface as ifc
from .damage_hold import take_due
from .entry import run
from .params import ConfigParameters


class DamageInjector(Node):
    """The damage injector node."""

    def __init__(self):
        super().__init__(ifc.DAMAGE_NODE)
        self.params = ConfigParameters(self, ('damage.',))
        self.disabled = set()
        self.pubs = {leg: self.create_publisher(Bool, ifc.leg_topic(leg, 'enabled'), ifc.LATCHED) for leg in LEGS}
        for leg in LEGS:
            self.create_service(SetBool, ifc.disable_service(leg),
                                lambda req, resp, leg=leg: self._on_disable(leg, req, resp))
        self.create_service(Trigger, ifc.RESTORE_ALL, self._on_restore_all)
        self.create_service(Trigger, ifc.STATUS, self._on_status)
        self.schedule = parse_schedule(self.params.config.damage.schedule)
        self.next_entry = 0
        self.last_clock = 0.0
        self.joined = False        # until the first /clock sample
        if self.schedule:
            plan = '; '.join(f'{t:g} s: {",".join(legs) or "restore all"}' for t, legs in self.schedule)
            self.get_logger().info(f'damage schedule ({self.mode}): {plan}')
        # evaluated on every /clock sample: the lock-step simulator waits for it at a scheduled step
        self.create_subscription(ClockMsg, ifc.CLOCK, self._on_clock, 10)
        self._publish_all()

    @property
    def mode(self):
        return self.params.config.damage.mode

    def _on_clock(self, msg):
        now = ifc.seconds(msg.clock)
        if not self.joined and now > 0:
            self.get_logger().info(f'joined the run at t = {now:.1f} s: the schedule\'s damage due by now is '
                                   'applied, every other leg is published enabled (legs disabled through the '
                                   'services before this node (re)started are not remembered)')
        self.joined = True
        if now < self.last_clock:                      # simulator reset
            self.next_entry = 0
            self._set(set())
            self.get_logger().info('simulator reset: all legs restored, schedule re-armed')
        self.last_clock = now
        self.next_entry, legs = take_due(self.schedule, self.next_entry, now)
        if legs is not None:                           # only the last of several due entries
            self._set(set(legs))
            self.get_logger().info(f'scheduled damage at t = {now:.1f} s: {self._describe()}')

    def _set(self, disabled):
        changed = disabled ^ self.disabled
        self.disabled = set(disabled)
        for leg in LEGS:
            if leg in changed:
                self.pubs[leg].publish(Bool(data=leg not in self.disabled))

    def _publish_all(self):
        for leg in LEGS:
            self.pubs[leg].publish(Bool(data=leg not in self.disabled))

    def _describe(self):
        legs = [leg for leg in LEGS if leg in self.disabled]
        return f'disabled: {", ".join(legs) if legs else "none"}; mode: {self.mode}'

    def _on_disable(self, leg, request, response):
        want = bool(request.data)
        was = leg in self.disabled
        response.success = True
        if want == was:
            response.message = f'{leg} was already {"disabled" if was else "enabled"}; nothing changed'
        else:
            self._set(self.disabled | {leg} if want else self.disabled - {leg})
            response.message = f'{leg} {"disabled (" + self.mode + ")" if want else "restored"}'
        self.get_logger().info(response.message)
        return response

    def _on_restore_all(self, request, response):
        before = [leg for leg in LEGS if leg in self.disabled]
        self._set(set())
        response.success = True
        response.message = f'restored {", ".join(before)}' if before else 'all legs were already enabled'
        self.get_logger().info(f'restore_all: {response.message}')
        return response

    def _on_status(self, request, response):
        response.success = True
        response.message = self._describe()
        return response


def main(args=None):
    return run(DamageInjector, args)


if __name__ == '__main__':
    raise SystemExit(main())
