"""Topic, service and node names and QoS of the public interface (INTERFACE.md), in one place."""
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

SIM_NODE = 'hexapod_sim'
GLAND_NODE = 'hormone_gland'
DAMAGE_NODE = 'damage_injector'

CLOCK = '/clock'
JOINT_STATES = '/hexapod/joint_states'
ODOM = '/hexapod/odom'
CONCENTRATION = '/hormone/concentration'
STIMULUS = '/hormone/stimulus'
BINDING = '/hormone/binding'
RESET = '/hexapod_sim/reset'
PAUSE = '/hexapod_sim/pause'
RESTORE_ALL = '/damage_injector/restore_all'
STATUS = '/damage_injector/status'
ODOM_FRAME, BASE_FRAME = 'odom', 'base_link'


def cpg_node_name(leg):
    return f'cpg_{leg}'


def leg_topic(leg, name):
    """``/hexapod/<LEG>/<name>`` for foot_contact, joint_command, frequency_input, receptor, enabled."""
    return f'/hexapod/{leg}/{name}'


def disable_service(leg):
    return f'/hexapod/{leg}/disable'


# The lock-step chain (contacts -> gland -> concentration -> CPGs -> commands -> sim) carries one
# sample per topic per control step and each is consumed before the next is produced, so depth 1
# is lossless; transient local lets a late or restarted node pick up the current step.
LATCHED = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)
# Streams for observers (recorders, plots): deep enough that a slow reader loses nothing.
STREAM = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100, reliability=ReliabilityPolicy.RELIABLE,
                    durability=DurabilityPolicy.VOLATILE)
