"""``cpg_node``: one leg's CPG and hormone receptor as node ``cpg_<LEG>`` (parameter ``leg``).

On every ``/hormone/concentration`` sample (one per control step) the leg's receptor binds or
holds (MI_i), the CPG steps once, and the node publishes the leg's ``joint_command``,
``frequency_input`` and ``receptor``. The step index counts samples. A node started mid-run takes
it from ``/clock`` and acts on the newest latched concentration sample (first_clock). A backward
clock jump (simulator reset) restarts the leg.
"""
import math

from rcl_interfaces.msg import ParameterDescriptor
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import Bool, Float64

from ..core.controller import LegController
from ..core.legs import LEGS, joint_names
from . import interface as ifc
from .entry import parameter_argument, run
from .first_clock import FirstClock
from .params import ConfigParameters, StartupError

LEG_DESCRIPTION = f'which leg this node drives (required): one of {", ".join(LEGS)}'
MI_KEYS = ('hormone.mi_gain', 'hormone.mi_offset', 'hormone.mi_min', 'hormone.mi_max')  # Eq. 4, used here


class CpgNode(Node):
    """One leg's controller."""

    def __init__(self, leg):
        if leg not in LEGS:
            raise StartupError(f'parameter leg: {leg!r} is not one of {", ".join(LEGS)} (use -p leg:=L1)')
        super().__init__(ifc.cpg_node_name(leg))
        self.declare_parameter('leg', leg, ParameterDescriptor(description=LEG_DESCRIPTION, read_only=True))
        self.leg = leg
        self.params = ConfigParameters(self, ('mechanism', 'control_period', 'cpg.', 'receptors.', 'tripod.',
                                              *MI_KEYS), writable=MI_KEYS, on_change=self._on_config)
        self.controller = LegController(leg, self.params.config)
        self.step = None
        self.command_pub = self.create_publisher(JointState, ifc.leg_topic(leg, 'joint_command'), ifc.HISTORY)
        self.mi_pub = self.create_publisher(Float64, ifc.leg_topic(leg, 'frequency_input'), ifc.HISTORY)
        self.receptor_pub = self.create_publisher(Bool, ifc.leg_topic(leg, 'receptor'), ifc.HISTORY)
        self.create_subscription(Float64, ifc.CONCENTRATION, self._on_concentration, ifc.CHAIN_IN)
        self.pending = None        # the newest concentration sample before the first step
        self.settle = ifc.ResetSettle()   # samples just after a reset were sent before it
        self.first_clock = FirstClock(self, self.params.config.control_period, self._on_first_step)
        self.jump = self.get_clock().create_jump_callback(ifc.BACKWARD_JUMP, post_callback=self._on_time_jump)
        self.get_logger().info(f'{leg}: {self.params.config.mechanism}, receptor schedule '
                               f'{self.params.config.receptor_schedule}')

    def _on_config(self, config, changed):
        self.controller.config = config                     # what a reset builds the receptor from
        self.controller.receptor.hormone_config = config.hormone

    def _on_time_jump(self, jump):
        self.controller.reset()
        self.step = None
        self.settle.start()

    def _on_first_step(self):
        if self.step is None:
            self.step = self.first_clock.index
        pending, self.pending = self.pending, None
        self._on_concentration(pending)

    def _on_concentration(self, msg):
        if not math.isfinite(msg.data):
            self.get_logger().warn(f'ignored non-finite {ifc.CONCENTRATION} sample: {msg.data}',
                                   throttle_duration_sec=1.0)
            return
        if not self.first_clock.open:
            self.pending = msg
            self.first_clock.sample()
            return
        if self.settle.active():
            return
        if self.step is None:  # after a reset
            self.step = ifc.clock_step(self, self.params.config.control_period)
        targets = self.controller.step(self.step, msg.data)
        command = JointState(name=list(joint_names(self.leg)), position=[float(v) for v in targets])
        command.header.stamp = ifc.stamp(self.step, self.params.config.control_period)  # the step it is for
        self.step += 1
        # the receptor before the command: once the sim has every command it moves on, and the
        # gland must not be left without this step's receptor if the node dies in between
        self.receptor_pub.publish(Bool(data=bool(self.controller.bound)))
        self.command_pub.publish(command)
        self.mi_pub.publish(Float64(data=float(self.controller.frequency_input)))


def main(args=None):
    return run(lambda: CpgNode(parameter_argument('leg', args)), args)


if __name__ == '__main__':
    raise SystemExit(main())
