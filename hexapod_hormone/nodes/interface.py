"""Topic, service and node names and QoS of the public interface (INTERFACE.md), in one place."""
import time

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


def seconds(time):
    """A builtin_interfaces/Time in s."""
    return time.sec + time.nanosec * 1e-9


def clock_step(node, control_period):
    """The control step of ``node``'s clock now (sim time under use_sim_time)."""
    return round(node.get_clock().now().nanoseconds * 1e-9 / control_period)


# lock-step keeps a command stamped at most this many steps after the one it waits for
MAX_STEPS_AHEAD = 100


def command_offset(when, step, control_period):
    """How many steps after ``step`` a command stamped ``when`` is for (a CPG node stamps its
    command with its step), or None for an earlier step, one more than MAX_STEPS_AHEAD later, or a
    stamp that is no step (a command published by hand is stamped 0)."""
    stamped = round(seconds(when) / control_period)
    offset = stamped - step
    if stamp(stamped, control_period) == when and 0 <= offset <= MAX_STEPS_AHEAD:
        return offset
    return None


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
# After a reset the simulator publishes only /clock for RESET_GRACE_S, then step 0. Chain samples
# that reach the gland or a CPG within RESET_SETTLE_S of the jump were sent before the reset (the
# chain was mid-step): taken for step 0 they put the CPGs a step ahead, or left the gland waiting
# for the rest of a stale step's commands, and lock-step held at t = 0 for good (seen once in a
# loaded test run). So they are dropped.
RESET_GRACE_S = 0.3
RESET_SETTLE_S = 0.15


class ResetSettle:
    """The RESET_SETTLE_S after a backward clock jump, in which a chain node drops chain samples."""

    def __init__(self):
        self.until = 0.0

    def start(self):
        self.until = time.monotonic() + RESET_SETTLE_S

    def active(self):
        return time.monotonic() < self.until


# ``enabled`` (the damage injector's, latched) is read with depth 1 and transient local, so a late
# or restarted node picks up the current state.
LATCHED = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)
# The lock-step chain (contacts -> gland -> concentration -> CPGs -> receptors and commands -> sim,
# gland) carries one sample per topic per control step; its readers are transient local, so a late
# or restarted node picks up the current step. Users may publish into it by hand (INTERFACE.md's
# fault case): a second writer's sample must not replace the chain's own before the reader took it
# (with depth 1, one stray sample at the wrong moment held the lock-step sim forever), so the
# readers keep more. A late-joining reader gets that much history: the sim ignores commands until
# it starts a run, and the gland and the CPGs act only on the newest sample of a replay burst
# (first_clock); a restarted gland may pair its first update with an older command (it restarts
# from H_C = 0 anyway).
CHAIN_IN = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100, reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL)
# Writers of per-step topics keep a deeper history, so that a slow or late observer (the recorder)
# still receives every step.
HISTORY = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)
# Observers that must see every sample: a reader queue as deep as the writers' history, and that
# history from before they joined.
OBSERVER = HISTORY
