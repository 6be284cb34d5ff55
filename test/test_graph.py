"""The node graph started by scripts/launch.sh: interface, services, parameters and faults.

One graph (lock-step, iAHM, no scheduled damage) serves every test of this module; tests that
change it (damage, a killed CPG node) undo what they did or come last.
"""
import math
import os
import re
import signal
import subprocess
import time
from pathlib import Path

import numpy as np
import pytest
from nav_msgs.msg import Odometry
from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
from rcl_interfaces.srv import GetParameters, SetParameters
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Bool, Float64
from std_srvs.srv import SetBool, Trigger

from graph_harness import EXECUTABLES, Graph, Probe, assert_stopped_cleanly, ros_env, wait_until
from hexapod_hormone.core.config import Config
from hexapod_hormone.core.legs import LEGS, joint_names
from hexapod_hormone.nodes import idle_poll
from hexapod_hormone.sim.world import World

LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
VOLATILE = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
DEEP = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)  # every live sample, none replaced
HISTORY = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)

TOPICS = {
    '/clock': 'rosgraph_msgs/msg/Clock',
    '/hexapod/joint_states': 'sensor_msgs/msg/JointState',
    '/hexapod/odom': 'nav_msgs/msg/Odometry',
    '/hormone/concentration': 'std_msgs/msg/Float64',
    '/hormone/stimulus': 'std_msgs/msg/Float64',
    '/hormone/binding': 'std_msgs/msg/Float64',
    **{f'/hexapod/{leg}/{name}': kind for leg in LEGS for name, kind in (
        ('foot_contact', 'std_msgs/msg/Float64'), ('joint_command', 'sensor_msgs/msg/JointState'),
        ('frequency_input', 'std_msgs/msg/Float64'), ('receptor', 'std_msgs/msg/Bool'),
        ('enabled', 'std_msgs/msg/Bool'))},
}
SERVICES = {
    **{f'/hexapod/{leg}/disable': 'std_srvs/srv/SetBool' for leg in LEGS},
    '/damage_injector/restore_all': 'std_srvs/srv/Trigger',
    '/damage_injector/status': 'std_srvs/srv/Trigger',
    '/hexapod_sim/reset': 'std_srvs/srv/Trigger',
    '/hexapod_sim/pause': 'std_srvs/srv/SetBool',
}
NODES = {'hexapod_sim', 'hormone_gland', 'damage_injector', *(f'cpg_{leg}' for leg in LEGS)}
TYPES = {'std_msgs/msg/Float64': Float64, 'std_msgs/msg/Bool': Bool, 'sensor_msgs/msg/JointState': JointState,
         'nav_msgs/msg/Odometry': Odometry, 'rosgraph_msgs/msg/Clock': Clock}


@pytest.fixture(scope='module')
def graph(tmp_path_factory):
    g = Graph(tmp_path_factory.mktemp('graph'), '--duration', '0', '--damage', 'none')
    probe = Probe(g.domain)
    clock = probe.collect(Clock, '/clock', VOLATILE)
    if not probe.spin_until(lambda: len(clock) > 20, timeout=60):
        probe.close()
        g.kill()
        pytest.fail(f'the graph did not start:\n{g.log("hexapod_sim")}')
    yield g, probe
    probe.close()
    assert g.interrupt() == 0


def sim_time(probe, timeout=10.0):
    """The sim time of the first /clock sample after this call, from one subscription per probe
    (one per call piled up readers on the module's probe)."""
    if not hasattr(probe, 'clock'):
        probe.clock = probe.collect(Clock, '/clock', VOLATILE)
    seen = len(probe.clock)
    assert probe.spin_until(lambda: len(probe.clock) > seen, timeout)
    return probe.clock[-1].clock.sec + probe.clock[-1].clock.nanosec * 1e-9


def latest(probe, msg_type, topic, predicate, timeout):
    """Spin until the newest message on ``topic`` satisfies ``predicate``; returns elapsed seconds."""
    received = probe.collect(msg_type, topic, LATCHED)
    start = time.monotonic()
    assert probe.spin_until(lambda: received and predicate(received[-1]), timeout), \
        f'{topic}: last {received[-1] if received else None}'
    return time.monotonic() - start


def test_graph_has_the_nine_nodes(graph):
    _, probe = graph
    assert probe.spin_until(lambda: NODES <= set(probe.node.get_node_names()), timeout=10)


def test_graph_exposes_every_topic_and_service_with_its_type(graph):
    _, probe = graph
    assert probe.spin_until(lambda: all(t in probe.topics() for t in TOPICS), timeout=10)
    topics, services = probe.topics(), probe.services()
    for name, kind in TOPICS.items():
        assert topics[name] == [kind], name
    for name, kind in SERVICES.items():
        assert services.get(name) == [kind], name


@pytest.mark.parametrize('topic', sorted(TOPICS))
def test_every_topic_carries_data(graph, topic):
    """A live sample: a volatile reader gets none of the writers' history, so a topic that stopped
    after its first samples fails. ``enabled`` changes only on damage: its latched sample counts."""
    _, probe = graph
    latched = topic.endswith('/enabled')
    received = probe.collect(TYPES[TOPICS[topic]], topic, LATCHED if latched else VOLATILE)
    assert probe.spin_until(lambda: len(received) >= (1 if latched else 3), timeout=10), topic


def test_joint_states_name_all_19_joints_and_odom_frames(graph):
    _, probe = graph
    states = probe.collect(JointState, '/hexapod/joint_states', VOLATILE)
    odom = probe.collect(Odometry, '/hexapod/odom', VOLATILE)
    assert probe.spin_until(lambda: states and odom, timeout=10)
    assert len(states[-1].name) == 19 and len(states[-1].position) == 19 and 'BJ' in states[-1].name
    assert (odom[-1].header.frame_id, odom[-1].child_frame_id) == ('odom', 'base_link')
    assert 0.02 < odom[-1].pose.pose.position.z < 0.07


def test_disable_r2_lifts_its_foot_within_one_second_and_false_restores_it(graph):
    """Within 1 s of the call R2's ``enabled`` is false and its contact 0, and it stays 0 for 3 s of
    sim time (a walking R2 is in swing, at 0, for up to 1.6 s at a time, so one 0 sample proves
    nothing); ``false`` brings its stance back."""
    _, probe = graph
    enabled = probe.collect(Bool, '/hexapod/R2/enabled', LATCHED)
    contact = probe.collect(Float64, '/hexapod/R2/foot_contact', DEEP)     # every new sample
    assert probe.spin_until(lambda: enabled and enabled[-1].data and len(contact) > 40, timeout=20)
    assert max(c.data for c in contact[-40:]) > 0.0                         # it walks: stance in 4 s
    start = time.monotonic()
    response = probe.call(SetBool, '/hexapod/R2/disable', SetBool.Request(data=True))
    assert response.success and response.message == 'R2 disabled (lifted)'
    assert probe.spin_until(lambda: not enabled[-1].data, timeout=max(0.0, 1.0 - (time.monotonic() - start)))
    mark = len(contact)
    assert probe.spin_until(lambda: len(contact) > mark and contact[-1].data == 0.0,
                            timeout=max(0.0, 1.0 - (time.monotonic() - start))), contact[mark:]
    zero_from = len(contact) - 1
    assert probe.spin_until(lambda: len(contact) >= zero_from + 30, timeout=20)
    assert [c.data for c in contact[zero_from:]] == [0.0] * (len(contact) - zero_from)
    response = probe.call(SetBool, '/hexapod/R2/disable', SetBool.Request(data=False))
    assert response.success and response.message == 'R2 restored'
    assert probe.spin_until(lambda: enabled[-1].data, timeout=1.0)
    mark = len(contact)
    assert probe.spin_until(lambda: any(c.data > 0.0 for c in contact[mark:]), timeout=20)


def test_disabling_a_disabled_leg_succeeds_and_says_so(graph):
    g, probe = graph
    probe.call(SetBool, '/hexapod/L3/disable', SetBool.Request(data=True))
    again = probe.call(SetBool, '/hexapod/L3/disable', SetBool.Request(data=True))
    assert again.success and again.message == 'L3 was already disabled; nothing changed'
    status = probe.call(Trigger, '/damage_injector/status', Trigger.Request())
    assert status.message == 'disabled: L3; mode: lifted'
    restored = probe.call(Trigger, '/damage_injector/restore_all', Trigger.Request())
    assert restored.success and restored.message == 'restored L3'
    assert wait_until(lambda: 'restore_all: restored L3' in g.log('damage_injector'), timeout=5)   # logged
    assert probe.call(Trigger, '/damage_injector/status', Trigger.Request()).message == \
        'disabled: none; mode: lifted'


def set_parameter(probe, node, name, value):
    kinds = {bool: ('bool_value', ParameterType.PARAMETER_BOOL),
             float: ('double_value', ParameterType.PARAMETER_DOUBLE),
             int: ('integer_value', ParameterType.PARAMETER_INTEGER),
             str: ('string_value', ParameterType.PARAMETER_STRING)}
    field, kind = kinds[type(value)]
    request = SetParameters.Request(parameters=[
        Parameter(name=name, value=ParameterValue(type=kind, **{field: value}))])
    return probe.call(SetParameters, f'/{node}/set_parameters', request).results[0]


def get_parameter(probe, node, name):
    return probe.call(GetParameters, f'/{node}/get_parameters', GetParameters.Request(names=[name])).values[0]


@pytest.mark.parametrize('node,name,value,reason', [
    ('hormone_gland', 'hormone.alpha', 2.0, r'hormone.alpha|range'),
    ('hormone_gland', 'hormone.decay_convention', 'linear', r"not one of clearance, retention"),
    ('hormone_gland', 'hormone.window', 10, r'read-only'),
    ('cpg_L1', 'mechanism', 'ahm', r'read-only'),
    ('damage_injector', 'damage.schedule', '10:R2', r'read-only'),
    ('hexapod_sim', 'sim.substeps', 12, r'read-only'),
    ('cpg_L1', 'use_sim_time', False, r"use_sim_time cannot change.*simulator's /clock"),
    ('hexapod_sim', 'use_sim_time', False, r'use_sim_time cannot change'),
])
def test_invalid_parameter_set_is_refused_and_not_applied(graph, node, name, value, reason):
    _, probe = graph
    before = get_parameter(probe, node, name)
    result = set_parameter(probe, node, name, value)
    assert not result.successful and re.search(reason, result.reason), result.reason
    assert get_parameter(probe, node, name) == before


def test_valid_parameter_set_is_applied(graph):
    """The gland uses the new gamma at once: H_R = gamma x H_C(t-1) with one receptor bound, so the
    binding per unit of concentration doubles with gamma (not only the parameter store changes)."""
    _, probe = graph
    concentration = probe.collect(Float64, '/hormone/concentration', DEEP)
    binding = probe.collect(Float64, '/hormone/binding', DEEP)

    def gamma_seen():
        """Mean H_R over mean H_C of the next 30 updates."""
        c0, b0 = len(concentration), len(binding)
        assert probe.spin_until(lambda: len(concentration) >= c0 + 30 and len(binding) >= b0 + 30, timeout=20)
        return np.mean([m.data for m in binding[b0:b0 + 30]]) / np.mean([m.data for m in concentration[c0:c0 + 30]])
    before = gamma_seen()
    assert set_parameter(probe, 'hormone_gland', 'hormone.gamma', 0.001).successful
    try:
        assert get_parameter(probe, 'hormone_gland', 'hormone.gamma').double_value == 0.001
        after = gamma_seen()
    finally:
        assert set_parameter(probe, 'hormone_gland', 'hormone.gamma', 0.0005).successful
    assert before == pytest.approx(0.0005, rel=0.15) and after == pytest.approx(0.001, rel=0.15), (before, after)


@pytest.mark.parametrize('names,positions,problem', [
    (['L1_TC', 'L1_CTr', 'Lx_FTi'], [0.1, 0.8, -2.1], 'joint names'),
    (list(joint_names('L1')), [0.1, 0.8], 'positions, expected 3'),
    (list(joint_names('L1')), [0.1, math.nan, -2.1], 'non-finite'),
])
def test_malformed_joint_command_is_dropped_with_a_warning(graph, names, positions, problem):
    g, probe = graph
    pub = probe.node.create_publisher(JointState, '/hexapod/L1/joint_command', LATCHED)  # as the graph's
    t0 = sim_time(probe)
    assert probe.spin_until(lambda: pub.get_subscription_count() >= 2, timeout=5)
    seen = len(g.log('hexapod_sim'))       # only what the sim says from now on counts
    pub.publish(JointState(name=names, position=positions))
    warning = re.compile(f'dropped malformed joint_command of L1: .*{problem}')
    assert probe.spin_until(lambda: warning.search(g.log('hexapod_sim')[seen:]), timeout=15)
    assert sim_time(probe) > t0  # still stepping
    probe.node.destroy_publisher(pub)


@pytest.mark.parametrize('topic,value,node,warning', [
    ('/hormone/concentration', math.nan, 'cpg_L1', 'ignored non-finite /hormone/concentration sample: nan'),
    ('/hexapod/L2/foot_contact', math.inf, 'hormone_gland', 'ignored non-finite foot_contact of L2: inf'),
])
def test_a_non_finite_chain_sample_is_ignored_with_a_warning(graph, topic, value, node, warning):
    g, probe = graph
    pub = probe.node.create_publisher(Float64, topic, LATCHED)
    hc = probe.collect(Float64, '/hormone/concentration', VOLATILE)
    try:
        assert probe.spin_until(lambda: pub.get_subscription_count() >= 1, timeout=5)
        t0 = sim_time(probe)
        pub.publish(Float64(data=value))
        assert probe.spin_until(lambda: warning in g.log(node), timeout=15), g.log(node)[-2000:]
        assert probe.spin_until(lambda: sim_time(probe) > t0 + 2.0, timeout=20)  # lock-step goes on
        assert all(math.isfinite(m.data) for m in hc[-10:])                     # the gland's H_C stays finite
    finally:
        probe.node.destroy_publisher(pub)


def stray_samples_keep_stepping(probe, msg_type, topic, messages, readers, gap):
    """Publish ``messages`` on ``topic`` as a second writer, ``gap`` s apart; whether lock-step then
    still advances 2 s of sim time (within 20 s)."""
    pub = probe.node.create_publisher(msg_type, topic, LATCHED)
    try:
        assert probe.spin_until(lambda: pub.get_subscription_count() >= readers, timeout=5)
        t0 = sim_time(probe)
        for msg in messages:
            pub.publish(msg)
            time.sleep(gap)
        return probe.spin_until(lambda: sim_time(probe) > t0 + 2.0, timeout=20)
    finally:
        probe.node.destroy_publisher(pub)


def test_a_burst_of_malformed_commands_never_costs_the_chain_a_step(graph):
    """A second writer on a chain topic must not push the CPG's own command out of a reader's
    queue: with depth-1 readers one malformed sample at the wrong moment held the sim forever."""
    _, probe = graph
    burst = [JointState(name=list(joint_names('L1')), position=[0.1, 0.8])] * 100
    assert stray_samples_keep_stepping(probe, JointState, '/hexapod/L1/joint_command', burst, 2, 0.005)


def test_a_well_formed_command_for_another_step_is_dropped_and_the_run_goes_on(graph):
    g, probe = graph
    pub = probe.node.create_publisher(JointState, '/hexapod/L2/joint_command', LATCHED)
    try:
        assert probe.spin_until(lambda: pub.get_subscription_count() >= 2, timeout=5)
        t0 = sim_time(probe)
        pub.publish(JointState(name=list(joint_names('L2')), position=[0.1, 0.8, -2.1]))  # stamped t = 0
        assert probe.spin_until(lambda: 'dropped joint_command of L2 stamped 0.000 s' in g.log('hexapod_sim'),
                                timeout=15)
        # the gland too: it would have correlated the stray angles with L2's contact
        assert probe.spin_until(lambda: 'ignored joint_command of L2 stamped 0.000 s' in g.log('hormone_gland'),
                                timeout=15)
        assert probe.spin_until(lambda: sim_time(probe) > t0 + 2.0, timeout=20)
    finally:
        probe.node.destroy_publisher(pub)


def test_pause_holds_sim_time_and_resume_continues(graph):
    _, probe = graph
    assert probe.call(SetBool, '/hexapod_sim/pause', SetBool.Request(data=True)).success
    held = sim_time(probe, timeout=15)  # the hold republishes /clock after 1 s
    time.sleep(0.5)
    assert sim_time(probe, timeout=15) == held
    assert probe.call(SetBool, '/hexapod_sim/pause', SetBool.Request(data=False)).success
    assert probe.spin_until(lambda: sim_time(probe) > held, timeout=10)


def idle_poll_requests(pid):
    """How many open files of process ``pid`` are the PM QoS CPU latency device."""
    fds = Path(f'/proc/{pid}/fd')
    return sum(os.readlink(fd) == idle_poll.DEVICE for fd in fds.iterdir() if fd.is_symlink())


def expected_idle_poll():
    """Whether the graph's sim node (shipped parameters: lock-step, cpu_idle_poll auto) can keep idle
    CPUs polling here: the cpuidle driver is haltpoll and the device is writable (root)."""
    return (idle_poll.wanted(Config(), idle_poll.cpuidle_driver())[0]
            and os.access(idle_poll.DEVICE, os.W_OK))


def test_the_lockstep_sim_keeps_idle_cpus_polling_while_it_runs(graph):
    """Requested from the start where cpu_idle_poll auto wants it and root may, dropped while paused,
    taken again on resume; otherwise the log says why there is none."""
    g, probe = graph
    sim = g.pid_of('sim_node')
    if not expected_idle_poll():
        assert 'idle CPUs left alone: ' in g.log('hexapod_sim') and idle_poll_requests(sim) == 0
        return
    assert 'keeping idle CPUs polling while lock-step runs' in g.log('hexapod_sim')
    assert idle_poll_requests(sim) == 1
    assert probe.call(SetBool, '/hexapod_sim/pause', SetBool.Request(data=True)).success
    assert idle_poll_requests(sim) == 0
    assert probe.call(SetBool, '/hexapod_sim/pause', SetBool.Request(data=False)).success
    assert idle_poll_requests(sim) == 1


def test_cpu_idle_poll_can_be_set_while_the_graph_runs(graph):
    """``ros2 param set /hexapod_sim cpu_idle_poll never`` drops the request at once, ``auto`` takes it
    again where it applies; a value that is not a choice is refused and changes nothing."""
    g, probe = graph
    sim = g.pid_of('sim_node')
    try:
        assert set_parameter(probe, 'hexapod_sim', 'cpu_idle_poll', 'never').successful
        assert idle_poll_requests(sim) == 0 and 'idle CPUs left alone: cpu_idle_poll is never' in g.log('hexapod_sim')
        refused = set_parameter(probe, 'hexapod_sim', 'cpu_idle_poll', 'off')
        assert not refused.successful and 'not one of auto, always, never' in refused.reason
        assert get_parameter(probe, 'hexapod_sim', 'cpu_idle_poll').string_value == 'never'
    finally:
        assert set_parameter(probe, 'hexapod_sim', 'cpu_idle_poll', 'auto').successful
    assert idle_poll_requests(sim) == int(expected_idle_poll())


def test_reset_restarts_sim_time_and_hormone(graph):
    _, probe = graph
    odom = probe.collect(Odometry, '/hexapod/odom', VOLATILE)
    concentration = probe.collect(Float64, '/hormone/concentration', DEEP)
    assert probe.spin_until(lambda: concentration and concentration[-1].data > 0.05, timeout=10)
    before = sim_time(probe)
    assert before > 1.0
    response = probe.call(Trigger, '/hexapod_sim/reset', Trigger.Request())
    assert response.success
    assert sim_time(probe) < before
    assert probe.spin_until(lambda: any(m.header.stamp.sec == 0 and m.header.stamp.nanosec == 0 for m in odom),
                            timeout=10)
    assert probe.spin_until(lambda: 0.0 in [m.data for m in concentration], timeout=10)  # H_C(0) = 0 again
    first = next(m for m in odom if m.header.stamp.sec == 0 and m.header.stamp.nanosec == 0)
    with World(Config()) as world:
        start = world.reset().position
    assert [first.pose.pose.position.x, first.pose.pose.position.y] == pytest.approx(start[:2], abs=1e-9)


def test_a_reset_at_t_0_changes_nothing_and_the_run_goes_on(graph):
    """No node can see a reset at t = 0 as a backward clock jump. Publishing step 0 again made the
    gland update twice, the CPGs stamp step 1 while the simulator waited for step 0, and lock-step
    held for good."""
    _, probe = graph
    assert probe.call(SetBool, '/hexapod_sim/pause', SetBool.Request(data=True)).success
    try:
        assert probe.call(Trigger, '/hexapod_sim/reset', Trigger.Request()).success
        time.sleep(1.0)         # past the reset's grace: step 0 is out and its commands have come
        assert sim_time(probe, timeout=15) == 0.0
        again = probe.call(Trigger, '/hexapod_sim/reset', Trigger.Request())
        assert again.success and again.message == 'already at the start pose, t = 0: nothing to reset'
    finally:
        assert probe.call(SetBool, '/hexapod_sim/pause', SetBool.Request(data=False)).success
    assert probe.spin_until(lambda: sim_time(probe) > 1.0, timeout=20)


def test_stray_concentration_samples_do_not_hold_lock_step(graph):
    """A well-formed /hormone/concentration sample published by hand (no step in a Float64) puts
    the CPGs that take it steps ahead; the simulator keeps their commands for the later steps they
    are stamped for instead of dropping them, which held the run for good. A reset then brings
    every CPG back in step, for the later tests."""
    g, probe = graph
    try:
        assert stray_samples_keep_stepping(probe, Float64, '/hormone/concentration', [Float64(data=0.3)] * 5, 6,
                                           0.037), g.log('hexapod_sim')[-2000:]
    finally:
        assert probe.call(Trigger, '/hexapod_sim/reset', Trigger.Request()).success
        assert probe.spin_until(lambda: sim_time(probe) > 1.0, timeout=20)


def test_killed_cpg_node_is_named_within_two_seconds_and_a_restarted_one_resumes(graph):
    g, probe = graph
    seen = len(g.log('hexapod_sim'))       # only what the sim says from now on counts
    subprocess.run(['kill', '-KILL', str(g.pid_of('leg:=R3'))], check=True)
    killed_at = time.monotonic()
    named = re.compile(r'holding at t = [\d.]+ s: waiting [\d.]+ s for joint_command of R3')
    assert probe.spin_until(lambda: named.search(g.log('hexapod_sim')[seen:]), timeout=2.0), \
        g.log('hexapod_sim')[-3000:]
    assert time.monotonic() - killed_at <= 2.0
    held = sim_time(probe, timeout=5)
    probe.spin_until(lambda: False, timeout=1.0)
    assert sim_time(probe, timeout=5) == held                    # it holds: sim time stands still
    assert g.pid_of('sim_node') and g.pid_of('hormone_node')    # and keeps running as a process
    assert idle_poll_requests(g.pid_of('sim_node')) == 0       # held up, it lets idle CPUs halt
    commands = probe.collect(JointState, '/hexapod/R3/joint_command', HISTORY)  # all, even before matching
    log = g.out / 'logs' / 'replacement_cpg_R3.log'
    replacement = subprocess.Popen([str(EXECUTABLES / 'cpg_node'), '--ros-args', '--params-file',
                                    str(g.out / 'params.yaml'), '-p', 'leg:=R3'],
                                   env=ros_env(g.domain), stdout=open(log, 'w'), stderr=subprocess.STDOUT)
    try:
        assert probe.spin_until(lambda: sim_time(probe) > held + 1.0, timeout=30)
        assert idle_poll_requests(g.pid_of('sim_node')) == int(expected_idle_poll())   # running again
        # it took up the run at the held step (its receptor slot depends on the step index)
        assert probe.spin_until(lambda: commands, timeout=10)
        first = commands[0].header.stamp
        assert first.sec + first.nanosec * 1e-9 == pytest.approx(held, abs=1e-6)
    finally:
        replacement.send_signal(signal.SIGINT)
        assert_stopped_cleanly({'cpg_R3': replacement.wait(timeout=10)}, {'cpg_R3': log.read_text()})

