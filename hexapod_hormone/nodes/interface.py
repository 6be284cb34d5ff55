"""Topic, service and node names and QoS of the public interface (INTERFACE.md), in one place."""
import numpy as np
from builtin_interfaces.msg import Time
from rclpy.clock import JumpThreshold
from rclpy.duration import Duration
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from ..core.legs import joint_names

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


def stamp(step, control_period):
    """Sim time of control step ``step`` as builtin_interfaces/Time (exact integer nanoseconds)."""
    ns = step * round(control_period * 1e9)
    return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def parse_command(leg, msg):
    """Targets (3,) rad from a ``joint_command``; raises ValueError describing a malformed one."""
    expected = list(joint_names(leg))
    if list(msg.name) != expected:
        raise ValueError(f'joint names {list(msg.name)} != {expected}')
    if len(msg.position) != 3:
        raise ValueError(f'{len(msg.position)} positions, expected 3')
    targets = np.array(msg.position, dtype=float)
    if not np.all(np.isfinite(targets)):
        raise ValueError(f'non-finite target {targets.tolist()}')
    return targets


# A backward jump of /clock means the simulator was reset: the gland and the CPGs restart.
BACKWARD_JUMP = JumpThreshold(min_forward=None, min_backward=Duration(nanoseconds=-1), on_clock_change=True)


# The lock-step chain (contacts -> gland -> concentration -> CPGs -> commands -> sim) carries one
# sample per topic per control step. Its readers keep depth 1 (each sample is consumed before the
# next is produced) and are transient local, so a late or restarted node picks up the current step.
LATCHED = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)
# ``joint_command`` is the chain topic users publish into by hand (INTERFACE.md's fault case). A
# second writer's sample must not replace the CPG's command before the reader took it (with
# depth 1 one malformed sample at the wrong moment held the lock-step sim forever), so its
# readers keep more. A late-joining reader gets that much history: the sim ignores commands until
# it starts a run; a restarted gland keeps each leg's newest but may pair its first update with an
# older one (it restarts from H_C = 0 anyway).
COMMANDS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100, reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL)
# Writers of per-step topics keep a deeper history, so that a slow or late observer (the recorder)
# still receives every step; chain readers other than joint_command's take only the newest.
HISTORY = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)
# Observers that must see every sample: a reader queue as deep as the writers' history, and that
# history from before they joined.
OBSERVER = HISTORY
