"""``cpg_node``: one leg's CPG and hormone receptor as node ``cpg_<LEG>`` (parameter ``leg``).

On every ``/hormone/concentration`` sample (one per control step) the leg's receptor binds or
holds (MI_i), the CPG steps once, and the node publishes the leg's ``joint_command``,
``frequency_input`` and ``receptor``. The step index counts samples. A node started mid-run takes
it from ``/clock``: the latched concentration can arrive before the first clock message, so the
first sample waits for that message. A backward clock jump (simulator reset) restarts the leg.
"""
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Bool, Float64

from ..core.controller import LegController
from ..core.legs import LEGS, joint_names
from . import interface as ifc
from .entry import parameter_argument, run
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
        self.create_subscription(Float64, ifc.CONCENTRATION, self._on_concentration, ifc.LATCHED)
        self.pending = None        # a first concentration sample that came before any clock message
        self.first_clock = self.create_subscription(Clock, ifc.CLOCK, self._on_first_clock,
                                                    QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT))
        self.jump = self.get_clock().create_jump_callback(ifc.BACKWARD_JUMP, post_callback=self._on_time_jump)
        self.get_logger().info(f'{leg}: {self.params.config.mechanism}, receptor schedule '
                               f'{self.params.config.receptor_schedule}')

    def _on_config(self, config, changed):
        self.controller.receptor.hormone_config = config.hormone

    def _on_time_jump(self, jump):
        self.controller.reset()
        self.step = None

    def _on_first_clock(self, msg):
        """Start the step count at the first clock message (the subscription ends with the next
        concentration sample: one clock message is all the node needs from it)."""
        if self.first_clock is None or self.step is not None:
            return
        self.step = round((msg.clock.sec + msg.clock.nanosec * 1e-9) / self.params.config.control_period)
        if self.pending is not None:
            pending, self.pending = self.pending, None
            self._on_concentration(pending)

    def _on_concentration(self, msg):
        if self.first_clock is not None and self.step is None:
            self.pending = msg
            return
        if self.first_clock is not None:
            self.destroy_subscription(self.first_clock)
            self.first_clock = None
        if self.step is None:  # after a reset
            self.step = round(self.get_clock().now().nanoseconds * 1e-9 / self.params.config.control_period)
        targets = self.controller.step(self.step, msg.data)
        command = JointState(name=list(joint_names(self.leg)), position=[float(v) for v in targets])
        command.header.stamp = ifc.stamp(self.step, self.params.config.control_period)  # the step it is for
        self.step += 1
        self.command_pub.publish(command)  # first: the sim waits for it
        self.receptor_pub.publish(Bool(data=bool(self.controller.bound)))
        self.mi_pub.publish(Float64(data=float(self.controller.frequency_input)))


def main(args=None):
    return run(lambda: CpgNode(parameter_argument('leg', args)), args)


if __name__ == '__main__':
    raise SystemExit(main())
