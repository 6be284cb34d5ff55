"""``sim_node``: the PyBullet world as node ``hexapod_sim`` (INTERFACE.md).

Lock-step (default): publish step k (foot contacts, ``/clock``, joint states, odometry), wait
until each leg's ``joint_command`` has arrived, apply them for one control period, publish step k+1.
While a command is missing the node holds, says which legs it waits for, and republishes
``/clock`` so a restarted node can find the current time. At a step where ``damage.schedule``
changes the disabled legs, the node publishes ``/clock`` first and holds the rest of the step until
the damage injector's ``enabled`` samples have made that change, so the damage lands at exactly
that step, as in the in-process runner. Real-time: a steady timer steps every control period with
the latest commands. While lock-step runs (not paused, not held up) the node may keep idle CPUs
polling (``cpu_idle_poll``, idle_poll).
"""
import math
import time

import numpy as np
from nav_msgs.msg import Odometry
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rosgraph_msgs.msg import Clock as ClockMsg
from sensor_msgs.msg import JointState
from std_msgs.msg import Bool, Float64
from std_srvs.srv import SetBool, Trigger

from ..core.cpg import stance_targets
from ..core.geometry import rotation_matrix
from ..core.legs import ALL_JOINTS, LEGS
from . import interface as ifc
from .damage_hold import DamageHold
from .entry import run
from .idle_poll import IdlePollRequest, cpuidle_driver, wanted
from .params import ConfigParameters, StartupError

WAIT_WARNING_S = 1.0      # hold this long before naming the missing legs
STARTUP_SETTLE_S = 0.5    # lock-step: once every chain endpoint exists, let observers match too


def body_twist(obs):
    """World-frame velocities rotated into the trunk frame (nav_msgs/Odometry convention)."""
    rot = rotation_matrix(obs.orientation)
    return rot.T @ obs.linear_velocity, rot.T @ obs.angular_velocity


class SimNode(Node):
    """The simulator node."""

    def __init__(self):
        super().__init__(ifc.SIM_NODE)
        self.params = ConfigParameters(self, ('mechanism', 'timing', 'control_period', 'seed', 'gui',
                                              'cpu_idle_poll', 'sim.', 'damage.'),
                                       writable=('cpu_idle_poll',), on_change=self._on_config)
        config = self.params.config
        from ..sim.display import display_problem
        from ..sim.world import World
        if problem := display_problem(config):
            raise StartupError(problem)
        self.world = World(config, measure_power=False)  # no topic carries the joint power
        self.lockstep = config.timing == 'lockstep'
        self.dt = config.control_period
        self.steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.targets = stance_targets()
        self.arrived = set()
        self.early = {}            # step -> {leg: (index, targets)}: commands stamped for a later step
        self.enabled = {leg: True for leg in LEGS}
        self.paused = False
        self.accepting = False
        self.lateness = []
        self.tick_origin, self.ticks, self.missed = None, 0, 0   # real time: see _measure_tick
        self.damage = DamageHold(config.damage.schedule, self.lockstep)
        self._create_interfaces()
        self.get_logger().info(f'{config.timing} mode, {config.mechanism}, physics dt '
                               f'{config.physics_dt * 1e3:.3f} ms, {"GUI" if config.gui else "headless"}')
        self.idle_poll, why_not = wanted(config, cpuidle_driver())
        self.idle_request, self.idle_poll_logged = None, False
        if self.lockstep and not self.idle_poll:
            self.get_logger().info(f'idle CPUs left alone: {why_not}')
        self.obs = self.world.reset()
        if self.lockstep:
            self.ready_since, self.last_warning = None, 0.0
            self.startup_timer = self.create_timer(0.1, self._await_graph, clock=self.steady)
        else:
            self._start(self.obs, grace=False)

    def _missing_endpoints(self):
        """Chain endpoints that do not exist yet: the gland's contact subscriptions, the CPGs'
        command publishers and the gland's concentration publisher."""
        missing = [f'subscriber of {t}' for t in (ifc.leg_topic(leg, 'foot_contact') for leg in LEGS)
                   if self.count_subscribers(t) == 0]
        missing += [f'publisher of {t}' for t in (ifc.leg_topic(leg, 'joint_command') for leg in LEGS)
                    if self.count_publishers(t) == 0]
        if self.count_publishers(ifc.CONCENTRATION) == 0:
            missing.append(f'publisher of {ifc.CONCENTRATION}')
        return missing

    def _await_graph(self):
        """Lock-step start: publish step 0 once the whole chain is there (and has settled), so
        that the run, and any recorder started with it, begins with every node in place."""
        now = time.monotonic()
        missing = self._missing_endpoints()
        if missing:
            self.ready_since = None
            if now - self.last_warning >= 5.0:
                self.last_warning = now
                self.get_logger().info(f'waiting for the graph: no {", ".join(missing[:3])}'
                                       f'{f" (+{len(missing) - 3} more)" if len(missing) > 3 else ""}')
            return
        if self.ready_since is None:
            self.ready_since = now
        elif now - self.ready_since >= STARTUP_SETTLE_S:
            self.destroy_timer(self.startup_timer)
            self._start(self.obs, grace=False)

    def _create_interfaces(self):
        self.clock_pub = self.create_publisher(ClockMsg, ifc.CLOCK, 10)
        self.joint_pub = self.create_publisher(JointState, ifc.JOINT_STATES, ifc.HISTORY)
        self.odom_pub = self.create_publisher(Odometry, ifc.ODOM, ifc.HISTORY)
        self.contact_pubs = [self.create_publisher(Float64, ifc.leg_topic(leg, 'foot_contact'), ifc.HISTORY)
                             for leg in LEGS]
        for i, leg in enumerate(LEGS):
            self.create_subscription(JointState, ifc.leg_topic(leg, 'joint_command'),
                                     lambda msg, i=i, leg=leg: self._on_command(i, leg, msg), ifc.CHAIN_IN)
            self.create_subscription(Bool, ifc.leg_topic(leg, 'enabled'),
                                     lambda msg, leg=leg: self._on_enabled(leg, msg.data), ifc.LATCHED)
        self.create_service(Trigger, ifc.RESET, self._on_reset)
        self.create_service(SetBool, ifc.PAUSE, self._on_pause)
        self.watchdog = self.create_timer(0.25, self._on_watchdog, clock=self.steady)
        if not self.lockstep:
            self.tick = self.create_timer(self.dt, self._on_tick, clock=self.steady)
        self.grace_timer = None

    # --- stepping -------------------------------------------------------------------------------
    def _start(self, obs, grace):
        """Begin at ``obs`` (step 0): publish it now, or after the reset grace period."""
        self.obs = obs
        self.damage.reset()
        self.arrived.clear()
        self.early.clear()
        self._wait_from_now()
        if not grace:
            self.accepting = True
            self._poll_idle_cpus(not self.paused)
            self._publish(obs)
            return
        self.accepting = False
        self._publish_clock(obs.step)
        self.grace_timer = self.create_timer(ifc.RESET_GRACE_S, self._end_grace, clock=self.steady)

    def _end_grace(self):
        self.destroy_timer(self.grace_timer)
        self.grace_timer = None
        self.accepting = True
        self._wait_from_now()
        self._publish(self.obs)

    def _step(self):
        self._poll_idle_cpus(True)    # again, after a hold
        self.obs = self.world.step(self.targets)
        self.arrived.clear()
        for leg, (i, targets) in self.early.pop(self.obs.step, {}).items():   # CPGs ahead (_step_offset)
            self.targets[i] = targets
            self.arrived.add(leg)
        self._wait_from_now()
        self._publish(self.obs)
        self._step_if_complete()

    def _wait_from_now(self):
        """A step starts waiting for its commands: its hold is named after WAIT_WARNING_S, however
        recent the previous hold's message."""
        self.waiting_since = time.monotonic()
        self.last_warning = 0.0

    def _step_if_complete(self):
        if self.lockstep and not self.paused and not self.damage.holding and len(self.arrived) == len(LEGS):
            self._step()

    def _on_command(self, i, leg, msg):
        try:
            targets = ifc.parse_command(leg, msg)
        except ValueError as exc:
            self.get_logger().warn(f'dropped malformed joint_command of {leg}: {exc}')
            return
        if not self.accepting:
            return
        offset = self._step_offset(leg, msg.header.stamp) if self.lockstep else 0
        if offset is None:
            return
        if offset > 0:
            self.early.setdefault(self.obs.step + offset, {})[leg] = (i, targets)
            return
        self.targets[i] = targets
        self.arrived.add(leg)
        self._step_if_complete()

    def _step_offset(self, leg, stamp):
        """How many steps after the one lock-step waits for a command is stamped for (a CPG node
        stamps its command with its step), or None (dropped, with a warning) for an earlier step or
        a stamp that is no step, so a stray command cannot stand in for the CPG's. A later step's
        command is kept for it: stray /hormone/concentration samples put CPGs steps ahead, and
        dropping their commands held the run for good."""
        offset = ifc.command_offset(stamp, self.obs.step, self.dt)
        if offset is not None:
            if offset:
                self.get_logger().warn(f'joint_command of {leg} is stamped {offset} step(s) ahead: kept for that '
                                       'step (a CPG that runs ahead, or another publisher)', throttle_duration_sec=1.0)
            return offset
        self.get_logger().warn(f'dropped joint_command of {leg} stamped {ifc.seconds(stamp):.3f} s: '
                               f'the step waits for t = {self.obs.t:.3f} s', throttle_duration_sec=1.0)
        return None

    def _on_tick(self):
        self._measure_tick()
        if not self.paused and self.accepting:
            self._step()

    def _measure_tick(self):
        """Lateness of this call against the timer's own period, and how many periods the timer
        skipped since the first measured tick (rcl skips missed periods, so a stall longer than a
        period shows as missed periods, not as lateness). Measured from the first step that has all
        six commands, so the start-up, while the other nodes still start, does not count."""
        late = self.dt - self.tick.time_until_next_call() * 1e-9
        if self.tick_origin is None:
            if len(self.arrived) < len(LEGS):
                return
            self.tick_origin = time.monotonic() - late
        self.lateness.append(late)
        self.missed = math.floor((time.monotonic() - self.tick_origin) / self.dt) - self.ticks
        self.ticks += 1

    def _on_watchdog(self):
        if self.paused:
            self._publish_clock(self.obs.step)  # time stands still, and late joiners can see it
            return
        if not (self.lockstep and self.accepting):
            return
        if self.damage.holding:
            self._publish_clock(self.obs.step)  # an injector that joined after this step's /clock acts on it
            self._end_damage_hold()
            return
        waited = time.monotonic() - self.waiting_since
        missing = [leg for leg in LEGS if leg not in self.arrived]
        if waited >= WAIT_WARNING_S and missing:
            self._poll_idle_cpus(False)       # a graph held up idles: let CPUs halt
            self._publish_clock(self.obs.step)
            if time.monotonic() - self.last_warning >= 2.0:
                self.last_warning = time.monotonic()
                absent = self._missing_endpoints()     # e.g. the gland is gone, not the CPGs
                self.get_logger().warn(f'holding at t = {self.obs.t:.1f} s: waiting {waited:.1f} s for '
                                       f'joint_command of {", ".join(missing)}'
                                       + (f' (there is no {", no ".join(absent[:3])})' if absent else ''))

    # --- publishing -----------------------------------------------------------------------------
    def _publish_clock(self, step):
        now = ifc.stamp(step, self.dt)
        self.clock_pub.publish(ClockMsg(clock=now))
        return now

    def _disabled(self):
        return [leg for leg in LEGS if not self.enabled[leg]]

    def _publish(self, obs):
        """Step ``obs.step``, or only its /clock while scheduled damage is due (see damage_hold)."""
        if self.damage.due(obs.t, self._disabled()):
            self._publish_clock(obs.step)     # the injector acts on this clock sample
            return
        self._publish_step(obs)

    def _end_damage_hold(self):
        if not self.damage.release(self._disabled(), self.get_logger()):
            return
        self._wait_from_now()
        self._publish_step(self.obs)
        self._step_if_complete()

    def _publish_step(self, obs):
        """Foot contacts first (they start the chain gland -> CPGs -> commands of the next
        step), then /clock, joint states and odometry."""
        for pub, value in zip(self.contact_pubs, obs.contacts):
            pub.publish(Float64(data=float(value)))
        now = self._publish_clock(obs.step)
        joints = JointState(name=list(ALL_JOINTS), position=obs.joint_positions.tolist(),
                            velocity=obs.joint_velocities.tolist(), effort=obs.joint_efforts.tolist())
        joints.header.stamp = now
        self.joint_pub.publish(joints)
        self.odom_pub.publish(self._odometry(obs, now))

    def _odometry(self, obs, now):
        odom = Odometry()
        odom.header.stamp = now
        odom.header.frame_id, odom.child_frame_id = ifc.ODOM_FRAME, ifc.BASE_FRAME
        p, q = odom.pose.pose.position, odom.pose.pose.orientation
        p.x, p.y, p.z = (float(v) for v in obs.position)
        q.x, q.y, q.z, q.w = (float(v) for v in obs.orientation)
        linear, angular = body_twist(obs)
        t = odom.twist.twist
        t.linear.x, t.linear.y, t.linear.z = (float(v) for v in linear)
        t.angular.x, t.angular.y, t.angular.z = (float(v) for v in angular)
        return odom

    # --- damage and services --------------------------------------------------------------------
    def _on_enabled(self, leg, enabled):
        if self.enabled[leg] == enabled:
            return
        self.enabled[leg] = enabled
        self.world.set_disabled(self._disabled())
        mode = self.params.config.damage.mode
        self.get_logger().info(f'{leg} {"enabled" if enabled else f"disabled ({mode})"}')
        if self.damage.holding:
            self._end_damage_hold()

    def _on_reset(self, request, response):
        if self.obs.step == 0:
            return self._reset_at_start(response)
        obs = self.world.reset()
        self.world.set_disabled(self._disabled())
        self.targets = stance_targets()
        if self.grace_timer is not None:
            self.destroy_timer(self.grace_timer)
        self._start(obs, grace=True)
        response.success, response.message = True, 'robot back at its start pose, t = 0'
        return response

    def _reset_at_start(self, response):
        """A reset at t = 0 (nothing has stepped since the start or the last reset) changes nothing:
        the robot is at its start pose, and no node could see this reset as a backward clock jump,
        so publishing step 0 again would make the gland update twice and the CPGs stamp the next
        step, holding lock-step for good."""
        disabled = self._disabled()
        response.success = True
        response.message = ('already at the start pose, t = 0: nothing to reset'
                            + (f'; {", ".join(disabled)} stay(s) disabled (/damage_injector/restore_all restores '
                               'every leg)' if disabled else ''))
        return response

    def _poll_idle_cpus(self, on):
        """Take the idle-poll request (the run goes on, if ``cpu_idle_poll`` wants it: never in real-time
        mode) or drop it (paused, held up, stopping). A request the kernel refuses is not tried again."""
        if on and self.idle_poll and self.idle_request is None:
            request = IdlePollRequest()
            if not request.held:
                self.idle_poll = False
                self.get_logger().info(f'idle CPUs left alone: {request.problem} (the request needs write '
                                       'access to it: root, or a udev rule)')
                return
            if not self.idle_poll_logged:
                self.get_logger().info(f'keeping idle CPUs polling while lock-step runs: a CPU latency request of '
                                       f'0 us on {request.device}, dropped while paused or held up')
                self.idle_poll_logged = True
            self.idle_request = request
        elif not on and self.idle_request is not None:
            self.idle_request.release()
            self.idle_request = None

    def _on_config(self, config, changed):
        """``ros2 param set /hexapod_sim cpu_idle_poll ...``: take or drop the request at once (one
        refused before is tried again)."""
        self.idle_poll, why_not = wanted(config, cpuidle_driver())
        self.idle_poll_logged = False
        if not self.idle_poll:
            self._poll_idle_cpus(False)
            self.get_logger().info(f'idle CPUs left alone: {why_not}')
        self._poll_idle_cpus(not self.paused and self.accepting)

    def _on_pause(self, request, response):
        was = self.paused
        self.paused = bool(request.data)
        # a paused graph idles: let CPUs halt; and a resume before the run started (or in a reset's
        # grace period) leaves them to the first step
        self._poll_idle_cpus(not self.paused and self.accepting)
        response.success = True
        response.message = (f'{"paused" if self.paused else "running"}'
                            f'{" (unchanged)" if was == self.paused else ""} at t = {self.obs.t:.1f} s')
        self._step_if_complete()
        return response

    def lateness_summary(self):
        """p50 / p99 / max real-time tick lateness in ms and the periods missed (real-time mode)."""
        if not self.lateness:
            return 'no real-time ticks with all six commands'
        late = np.array(self.lateness) * 1e3
        return (f'tick lateness over {late.size} ticks: p50 {np.percentile(late, 50):.2f} ms, '
                f'p99 {np.percentile(late, 99):.2f} ms, max {late.max():.2f} ms; {self.missed} periods missed')

    def destroy_node(self):
        if not self.lockstep:
            self.get_logger().info(self.lateness_summary())
        self._poll_idle_cpus(False)
        self.world.close()
        return super().destroy_node()


def main(args=None):
    return run(SimNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
