"""The nodes' pure helpers and the parameter layer, in one process (no subprocesses, no DDS peers)."""
import math
import os
import re
import struct
import types
from collections import deque

import numpy as np
import pytest

from builtin_interfaces.msg import Time
import rclpy
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState
from std_srvs.srv import SetBool

from graph_harness import new_domain
from hexapod_hormone.core.config import Config
from hexapod_hormone.core.legs import LEGS, joint_names
from hexapod_hormone.nodes import damage_hold
from hexapod_hormone.nodes.damage_hold import DamageHold
from hexapod_hormone.nodes.entry import parameter_argument
from hexapod_hormone.nodes.params import ConfigParameters, StartupError, select_keys
from hexapod_hormone.nodes.interface import MAX_STEPS_AHEAD, command_offset, parse_command, stamp
from hexapod_hormone.nodes.recorder import MAX_LAG, Recorder
from hexapod_hormone.nodes import sim_node
from hexapod_hormone.nodes.sim_node import body_twist
from hexapod_hormone.nodes import idle_poll
from hexapod_hormone.nodes.idle_poll import IdlePollRequest


@pytest.mark.parametrize('step,period,sec,nanosec', [(0, 0.1, 0, 0), (3, 0.1, 0, 300_000_000),
                                                      (12345, 0.1, 1234, 500_000_000), (7, 0.05, 0, 350_000_000)])
def test_stamp_is_exact_integer_nanoseconds(step, period, sec, nanosec):
    t = stamp(step, period)
    assert (t.sec, t.nanosec) == (sec, nanosec)


@pytest.mark.parametrize('sec,nanosec,offset', [
    (0, 500_000_000, 0),          # the step waited for (5 at 10 Hz)
    (0, 700_000_000, 2),          # a later step: kept for it
    (10, 500_000_000, 100),       # ... up to MAX_STEPS_AHEAD
    (10, 600_000_000, None),      # ... not beyond
    (0, 400_000_000, None),       # an earlier step
    (0, 0, None),                 # a command published by hand (stamp 0)
    (0, 500_000_001, None),       # not a step
])
def test_command_offset_is_the_steps_a_command_is_stamped_ahead(sec, nanosec, offset):
    assert command_offset(Time(sec=sec, nanosec=nanosec), 5, 0.1) == offset
    assert MAX_STEPS_AHEAD == 100


# schedule "1:R2; 2:" at 10 Hz: R2 disabled at step 10, restored at step 20
@pytest.mark.parametrize('leg,enabled,clock_row,lockstep,late,row', [
    ('R2', False, 10, True, False, 10),    # the scheduled change, with the recorder's clock on its step
    ('R2', False, 9, True, False, 10),     # ... or still one step behind (the sample overtook /clock)
    ('R2', True, 19, True, False, 20),     # the scheduled restore
    ('R2', False, 5, True, False, 5),      # a service call before the schedule's entry
    ('R2', True, 15, True, False, 15),     # a service call restoring R2 between the entries
    ('L1', False, 9, True, False, 9),      # a leg the schedule does not touch
    ('R2', False, 9, False, False, 9),     # real time: where the recorder's clock is
    ('R2', False, 0, True, True, 10),      # R2's first sample, already disabled, and no /clock yet
    ('R2', False, 5, True, True, 10),      # ... or a recorder's clock that lags the damage
    ('R2', False, 25, True, True, 25),     # ... past every entry that disables R2: where its clock is
    ('L1', False, 0, True, True, 0),       # a first sample no entry explains
])
def test_recorder_puts_a_scheduled_enabled_change_on_its_step(leg, enabled, clock_row, lockstep, late, row):
    recorder = types.SimpleNamespace(lockstep=lockstep, schedule=[(10, {'R2'}), (20, set())])
    assert Recorder._scheduled_row(recorder, leg, enabled, clock_row, late) == row


def test_recorder_status_real_time_factor_is_over_the_last_5_s_and_starts_over_at_a_reset():
    recorder = types.SimpleNamespace(rates=deque())
    rtf = [Recorder._real_time_factor(recorder, wall, t) for wall, t in
           [(100.0, 0.0), (101.0, 10.0), (103.0, 20.0), (106.5, 55.0), (107.0, 1.0), (108.0, 9.0)]]
    assert rtf == [0.0, 10.0, 20.0 / 3, 35.0 / 3.5, 0.0, 8.0]   # at 106.5 the window starts at 103


ALL_HEARD = set(range(6))


@pytest.mark.parametrize('lockstep,odom_rows,silent_rows,heard,written,silent', [
    (True, MAX_LAG + 1, 0, ALL_HEARD, 0, ['receptor_L3']),   # lock-step waits for the silent topic, says which
    (True, MAX_LAG, 0, ALL_HEARD, 0, None),                  # ... quietly while the lag is short
    (True, MAX_LAG + 1, MAX_LAG + 1, ALL_HEARD, MAX_LAG + 1, None),   # every sample there: every row written
    (True, MAX_LAG + 1, MAX_LAG + 1, {0, 1, 2, 3, 4}, 0, ['enabled_R3']),   # ... but no enabled sample of R3
    (True, 3, 3, set(), 0, None),                            # no injector heard yet: the rows wait for it
    (False, MAX_LAG + 1, 0, set(), 1, None),                 # real time falls back to the latest values instead
])
def test_recorder_names_a_silent_topic_that_holds_lockstep_rows(lockstep, odom_rows, silent_rows, heard, written,
                                                                silent):
    warnings, rows = [], []
    logger = types.SimpleNamespace(warn=lambda message, **_: warnings.append(message))
    recorder = types.SimpleNamespace(lockstep=lockstep, done=False, latest={}, heard=heard, get_logger=lambda: logger,
                                     queues={'odom': deque(range(odom_rows)),
                                             'concentration': deque([0.1] * odom_rows),
                                             'receptor_L3': deque([1.0] * silent_rows)})
    recorder._write = lambda: rows.append(recorder.latest['odom'])
    Recorder._drain(recorder)
    assert len(rows) == written
    named = [re.findall(r'\b(?:receptor|concentration|enabled)_\w+', w) for w in warnings]
    assert named == ([silent] if silent else [])


def test_a_recorder_past_its_duration_takes_no_more_samples():
    """Once done, samples are dropped at once. A recorder that had fallen behind (started with
    ``nice``, in a trial) kept queueing the graph's samples and warning that rows wait, and its spin
    loop, busy with them, did not get back to ``done`` for minutes, so the run did not end."""
    recorder = types.SimpleNamespace(done=True, queues={'odom': deque()})
    recorder._drain = lambda: pytest.fail('a done recorder drained')
    for _ in range(MAX_LAG + 1):
        Recorder._on_sample(recorder, 'odom', (60.0, (0, 0, 0), (0, 0, 0)))
    assert not recorder.queues['odom']


def test_parse_command_accepts_a_well_formed_command():
    msg = JointState(name=list(joint_names('R2')), position=[0.1, 0.8, -2.1])
    assert parse_command('R2', msg).tolist() == [0.1, 0.8, -2.1]


@pytest.mark.parametrize('names,positions,problem', [
    (['R2_TC', 'R2_CTr'], [0.1, 0.8], 'joint names'),
    (list(joint_names('L1')), [0.1, 0.8, -2.1], 'joint names'),   # another leg's command
    (list(joint_names('R2')), [0.1, 0.8, -2.1, 0.0], '4 positions, expected 3'),
    (list(joint_names('R2')), [0.1, math.inf, -2.1], 'non-finite'),
])
def test_parse_command_refuses_malformed_commands(names, positions, problem):
    with pytest.raises(ValueError, match=problem):
        parse_command('R2', JointState(name=names, position=positions))


class _Obs:
    def __init__(self, yaw, linear, angular):
        self.orientation = (0.0, 0.0, math.sin(yaw / 2), math.cos(yaw / 2))
        self.linear_velocity, self.angular_velocity = np.array(linear), np.array(angular)


def test_body_twist_rotates_world_velocity_into_the_trunk_frame():
    linear, angular = body_twist(_Obs(math.pi / 2, [0.0, 0.2, 0.0], [0.0, 0.0, 0.3]))
    assert linear == pytest.approx([0.2, 0.0, 0.0]) and angular == pytest.approx([0.0, 0.0, 0.3])


def test_select_keys_takes_sections_and_single_keys():
    assert select_keys(('mechanism', 'hormone.mi_gain')) == ['mechanism', 'hormone.mi_gain']
    assert select_keys(('hormone.mi_',)) == []  # a prefix is a whole section ending in '.'
    assert 'hormone.alpha' in select_keys(('hormone.',)) and 'seed' not in select_keys(('hormone.',))


@pytest.fixture
def context():
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=new_domain())
    yield ctx
    rclpy.try_shutdown(context=ctx)


def make_node(context, name='params_test', overrides=()):
    return rclpy.create_node(name, context=context, parameter_overrides=list(overrides),
                             automatically_declare_parameters_from_overrides=False)


def test_parameters_are_declared_with_description_range_and_read_only_flag(context):
    node = make_node(context)
    ConfigParameters(node, ('hormone.',), writable={'hormone.gamma'})
    gamma = node.describe_parameter('hormone.gamma')
    window = node.describe_parameter('hormone.window')
    convention = node.describe_parameter('hormone.decay_convention')
    assert gamma.description == 'binding rate gamma_i of Eq. 3 (all legs)' and not gamma.read_only
    assert (gamma.floating_point_range[0].from_value, gamma.floating_point_range[0].to_value) == (0.0, 1.0)
    assert window.read_only and window.integer_range[0].from_value == 2
    assert convention.additional_constraints == 'one of: clearance, retention'
    assert node.get_parameter('hormone.alpha').type_ == Parameter.Type.DOUBLE
    node.destroy_node()


def test_overrides_build_the_config_and_bad_overrides_refuse_to_start(context):
    node = make_node(context, overrides=[Parameter('hormone.gamma', value=0.002)])
    assert ConfigParameters(node, ('hormone.',)).config.hormone.gamma == 0.002
    node.destroy_node()
    for bad in (Parameter('hormone.gamma', value=2.0), Parameter('hormone.contact_signal', value='both')):
        node = make_node(context, 'params_bad', overrides=[bad])
        with pytest.raises(StartupError, match=bad.name):
            ConfigParameters(node, ('hormone.',))
        node.destroy_node()


@pytest.mark.parametrize('name,message', [
    ('hormone.gama', 'hormone.gama (did you mean hormone.gamma?)'),
    ('mechansim', 'mechansim (did you mean mechanism?)'),
    ('sim.gravity', 'sim.gravity: not keys'),
])
def test_a_name_like_a_config_key_that_is_none_refuses_to_start(context, name, message):
    node = make_node(context, 'params_typo', overrides=[Parameter(name, value=0.1), Parameter('mechanism', value='ahm')])
    with pytest.raises(StartupError, match=re.escape(f'unknown parameter(s) {message}')):
        ConfigParameters(node, ('hormone.',))
    node.destroy_node()


def test_ros_node_parameters_and_other_packages_names_pass(context):
    node = make_node(context, 'params_ros', overrides=[Parameter('use_sim_time', value=True),
                                                       Parameter('qos_overrides./clock.publisher.depth', value=5),
                                                       Parameter('leg', value='L1'), Parameter('gui', value=True),
                                                       Parameter('camera_fps', value=30)])
    assert ConfigParameters(node, ('hormone.',)).config.hormone.gamma == 0.0005   # other nodes' keys are fine
    node.destroy_node()


def test_runtime_set_is_validated_through_the_config_and_applied_only_when_valid(context):
    node = make_node(context)
    changes = []
    params = ConfigParameters(node, ('hormone.',), writable={'hormone.gamma', 'hormone.mi_min'},
                              on_change=lambda config, keys: changes.append(keys))
    refused = node.set_parameters([Parameter('hormone.mi_min', value=0.5)])[0]
    assert not refused.successful and 'must not exceed hormone.mi_max' in refused.reason
    assert params.config.hormone.mi_min == 0.02 and node.get_parameter('hormone.mi_min').value == 0.02
    assert not node.set_parameters([Parameter('hormone.window', value=10)])[0].successful
    assert node.set_parameters([Parameter('hormone.gamma', value=0.001)])[0].successful
    assert params.config.hormone.gamma == 0.001 and changes == [{'hormone.gamma'}]
    assert params.config == Config().replace({'hormone.gamma': 0.001})
    node.destroy_node()


@pytest.mark.parametrize('argv,value', [
    (['cpg_node', '--ros-args', '-p', 'leg:=R2'], 'R2'),
    (['cpg_node', '--ros-args', '--params-file', 'x.yaml', '--param', 'leg:=L1', '-r', '__node:=a'], 'L1'),
    (['cpg_node', '--ros-args', '-p', 'legs:=R2'], ''),
    (['cpg_node'], ''),
])
def test_parameter_argument_reads_a_command_line_override(argv, value):
    assert parameter_argument('leg', argv) == value


@pytest.mark.parametrize('files,override,value', [
    (['/**:\n  ros__parameters:\n    leg: R3\n'], None, 'R3'),            # launch_ros' Node(parameters=[...])
    (['/ns:\n  cpg_x:\n    ros__parameters:\n      leg: L2\n'], None, 'L2'),  # namespace / node sections
    (['/**:\n  ros__parameters:\n    leg: R3\n'], 'L1', 'L1'),            # -p wins over a file
    (['/**:\n  ros__parameters:\n    mechanism: ahm\n'], None, ''),       # no leg there
    (['not: [valid'], None, ''),                                          # rclpy reports a broken file
    (['a:\n  ros__parameters:\n    leg: L1\n', 'b:\n  ros__parameters:\n    leg: L1\n'], None, 'L1'),
])
def test_parameter_argument_reads_parameters_files(tmp_path, files, override, value):
    argv = ['cpg_node', '--ros-args']
    for k, text in enumerate(files):
        (tmp_path / f'{k}.yaml').write_text(text)
        argv += ['--params-file', str(tmp_path / f'{k}.yaml')]
    if override:
        argv += ['-p', f'leg:={override}']
    assert parameter_argument('leg', argv) == value


def test_parameter_argument_refuses_parameters_files_that_disagree(tmp_path):
    (tmp_path / 'a.yaml').write_text('a:\n  ros__parameters:\n    leg: L1\n')
    (tmp_path / 'b.yaml').write_text('b:\n  ros__parameters:\n    leg: R2\n')
    with pytest.raises(StartupError, match=r'give L1, R2; choose one with -p leg:='):
        parameter_argument('leg', ['cpg_node', '--ros-args', '--params-file', str(tmp_path / 'a.yaml'),
                                   '--params-file', str(tmp_path / 'b.yaml')])


LEGS_FILE = ''.join(f'cpg_{leg}:\n  ros__parameters:\n    leg: {leg}\n' for leg in ('L1', 'L2', 'R3'))


@pytest.mark.parametrize('text,remaps,value', [
    (LEGS_FILE, ['__node:=cpg_L2'], 'L2'),                                    # one file, a section per node
    (LEGS_FILE, ['cpg_node:__node:=cpg_R3'], 'R3'),                           # a remap for this node only
    ('/**:\n  ros__parameters:\n    leg: L1\n', ['__node:=anything'], 'L1'),  # every node
    ('/*/cpg_L1:\n  ros__parameters:\n    leg: L1\n', ['__node:=cpg_L1', '__ns:=/robot'], 'L1'),
    ('/**/cpg_L1:\n  ros__parameters:\n    leg: L1\n', ['__node:=cpg_L1', '__ns:=/a/b'], 'L1'),
    ('robot:\n  cpg_L1:\n    ros__parameters:\n      leg: L1\n', ['__node:=cpg_L1', '__ns:=/robot'], 'L1'),
    ('/robot/cpg_L1:\n  ros__parameters:\n    leg: L1\n', ['__node:=cpg_L1'], ''),   # another namespace
    (LEGS_FILE, ['__node:=cpg_R1'], ''),                                      # no section for it
])
def test_parameter_argument_reads_the_sections_for_the_remapped_node(tmp_path, text, remaps, value):
    (tmp_path / 'p.yaml').write_text(text)
    argv = ['cpg_node', '--ros-args', '--params-file', str(tmp_path / 'p.yaml')]
    for remap in remaps:
        argv += ['-r', remap]
    assert parameter_argument('leg', argv) == value


@pytest.mark.parametrize('text,remaps,message', [
    (LEGS_FILE, [], 'give L1, L2, R3; choose one'),                          # which node is this?
    ('/**:\n  ros__parameters:\n    leg: R3\n' + LEGS_FILE, ['__node:=cpg_L2'], 'give L2, R3 for /cpg_L2'),
])
def test_parameter_argument_refuses_sections_that_disagree_for_the_node(tmp_path, text, remaps, message):
    (tmp_path / 'p.yaml').write_text(text)
    argv = ['cpg_node', '--ros-args', '--params-file', str(tmp_path / 'p.yaml')]
    for remap in remaps:
        argv += ['--remap', remap]
    with pytest.raises(StartupError, match=message):
        parameter_argument('leg', argv)


@pytest.mark.parametrize('schedule, steps, disabled, held', [
    ('3:R2,L3', [2.9, 3.0], [], [False, True]),               # holds at the step that reaches 3 s
    ('3:R2,L3', [3.0], ['L3', 'R2'], [False]),                # already so (a service did it): no hold
    ('0.95:R2;1.0:L1', [1.0], [], [True]),                    # two entries due at one step: the last wins
])
def test_damage_hold_holds_exactly_the_steps_whose_legs_change(schedule, steps, disabled, held):
    hold = DamageHold(schedule, active=True)
    assert [hold.due(t, disabled) for t in steps] == held
    assert not DamageHold(schedule, active=False).due(steps[-1], disabled)   # real-time: never holds


def test_damage_hold_ends_when_the_legs_change_or_after_the_wait(monkeypatch):
    now = [100.0]
    monkeypatch.setattr(damage_hold.time, 'monotonic', lambda: now[0])
    hold = DamageHold('1:R2,L3; 2:', active=True)
    assert hold.due(1.0, []) and hold.holding
    warnings = []
    logger = type('Logger', (), {'warn': lambda self, text: warnings.append(text)})()
    assert not hold.release(['R2'], logger) and hold.holding    # half-way: still holding
    assert hold.release(['L3', 'R2'], logger) and not hold.holding and not warnings
    assert hold.due(2.0, ['L3', 'R2'])
    now[0] += damage_hold.WAIT_S
    assert hold.release(['L3', 'R2'], logger) and not hold.holding           # no injector: gives up
    assert warnings == ['scheduled damage at t = 2.0 s (none) not applied by damage_injector within 2 s; going on']
    hold.reset()
    assert hold.due(1.0, []) and hold.required == {'L3', 'R2'}              # a reset re-arms it


def test_a_cpg_nodes_accepted_mi_parameters_outlive_a_reset():
    """A simulator reset (a backward clock jump) rebuilds the leg's receptor; it used to take the
    start-up MI limits, while the parameter still read the accepted value."""
    from hexapod_hormone.nodes.cpg_node import CpgNode
    rclpy.init(domain_id=new_domain())
    try:
        node = CpgNode('L1')
        assert node.set_parameters([Parameter('hormone.mi_min', value=0.15)])[0].successful
        node._on_time_jump(None)
        node.controller.step(0, 0.0)            # L1's receptor binds at step 0: MI = clip(0.02, 0.15, ..)
        assert node.controller.frequency_input == 0.15
        node.destroy_node()
    finally:
        rclpy.try_shutdown()


def test_chain_samples_right_after_a_reset_were_sent_before_it_and_are_dropped():
    """Taken for step 0 they put a CPG a step ahead, or left the gland waiting for the rest of a
    stale step, and lock-step held at t = 0 for good."""
    import time
    from std_msgs.msg import Float64
    from hexapod_hormone.nodes import interface as ifc
    from hexapod_hormone.nodes.cpg_node import CpgNode
    from hexapod_hormone.nodes.hormone_node import HormoneNode
    rclpy.init(domain_id=new_domain())
    try:
        cpg, gland = CpgNode('L1'), HormoneNode()
        cpg.first_clock.open = gland.first_clock.open = True
        cpg._on_time_jump(None)
        gland._on_time_jump(None)
        cpg._on_concentration(Float64(data=0.5))
        gland._on_contact(0, 5.0)
        assert cpg.step is None and not gland.fresh_contact
        time.sleep(ifc.RESET_SETTLE_S)
        cpg._on_concentration(Float64(data=0.5))
        gland._on_contact(0, 5.0)
        assert cpg.step is not None and gland.fresh_contact == {0}
        cpg.destroy_node()
        gland.destroy_node()
    finally:
        rclpy.try_shutdown()


def test_a_recorder_without_a_clock_places_a_scheduled_damage_by_its_odometry(tmp_path):
    """A recorder whose /clock subscription has not matched (its clock reads 0) heard every leg
    enabled, has odometry up to step 79 and rows that wait for the gland, when "8:R2" disables R2:
    the change lands on step 80, not on row 0 (seen once: a record disabled from t = 0)."""
    import csv as csv_module
    rclpy.init(args=['--ros-args', '-p', 'damage.schedule:=8:R2'], domain_id=new_domain())
    try:
        recorder = Recorder(str(tmp_path / 'noclock.csv'), None)
        recorder.get_clock = lambda: types.SimpleNamespace(now=lambda: types.SimpleNamespace(nanoseconds=0))
        for i in range(len(LEGS)):
            recorder._on_enabled(i, True)
        late = [key for key in recorder.keys if key != 'concentration']
        for k in range(96):
            if k == 80:
                recorder._on_enabled(LEGS.index('R2'), False)
            recorder._on_sample('odom', (k * 0.1, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)))
            for key in late[1:]:
                recorder._on_sample(key, 0.0)
        for k in range(96):
            recorder._on_sample('concentration', 0.1)
        recorder.destroy_node()
    finally:
        rclpy.try_shutdown()
    rows = list(csv_module.DictReader(open(tmp_path / 'noclock.csv')))
    assert len(rows) == 96
    assert [r['enabled_R2'] for r in rows] == ['1.0'] * 80 + ['0.0'] * 16


def test_a_late_recorder_writes_a_scheduled_damage_from_its_step_whatever_the_order_of_the_samples(tmp_path):
    """A recorder that joins at t = 9.5 s of a run with "9:R2" gets the history, then the latched
    ``enabled`` samples in LEGS order: L1..R1 (no change) for the current row, R2's change for the
    scheduled step 90. R2's change used to wait behind them and rows 9.0-9.4 said R2 enabled."""
    import csv as csv_module
    rclpy.init(args=['--ros-args', '-p', 'damage.schedule:=9:R2'], domain_id=new_domain())
    try:
        recorder = Recorder(str(tmp_path / 'late.csv'), None)
        recorder.get_clock = lambda: types.SimpleNamespace(now=lambda: types.SimpleNamespace(nanoseconds=9_500_000_000))
        for k in range(96):
            recorder._on_sample('odom', (k * 0.1, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)))
            for key in recorder.keys[1:]:
                recorder._on_sample(key, 0.0)
        for i, leg in enumerate(('L1', 'L2', 'L3', 'R1', 'R2', 'R3')):
            recorder._on_enabled(i, leg != 'R2')
        recorder.destroy_node()
    finally:
        rclpy.try_shutdown()
    rows = list(csv_module.DictReader(open(tmp_path / 'late.csv')))
    assert [r['enabled_R2'] for r in rows[85:96]] == ['1.0'] * 5 + ['0.0'] * 6
    assert {r['enabled_L1'] for r in rows} == {'1.0'}


@pytest.mark.parametrize('timing,mode,driver,wanted', [
    ('lockstep', 'auto', 'haltpoll', True),
    ('lockstep', 'auto', 'intel_idle', False),
    ('lockstep', 'auto', '', False),             # no cpuidle driver to read (not Linux, no sysfs)
    ('lockstep', 'always', 'intel_idle', True),
    ('lockstep', 'never', 'haltpoll', False),
    ('realtime', 'always', 'haltpoll', False),       # it idles most of each period
])
def test_idle_poll_is_wanted_in_lockstep_where_the_mode_and_the_cpuidle_driver_say_so(timing, mode, driver, wanted):
    config = Config().replace({'timing': timing, 'cpu_idle_poll': mode})
    got, why_not = idle_poll.wanted(config, driver)
    assert got is wanted and (why_not == '') is wanted


def test_cpuidle_driver_is_read_from_sysfs_or_empty(tmp_path):
    (tmp_path / 'current_driver').write_text('haltpoll\n')
    assert idle_poll.cpuidle_driver(str(tmp_path / 'current_driver')) == 'haltpoll'
    assert idle_poll.cpuidle_driver(str(tmp_path / 'none')) == ''


def test_an_idle_poll_request_writes_0_and_holds_the_file_until_released(tmp_path):
    device = tmp_path / 'cpu_dma_latency'
    device.write_bytes(b'')
    request = IdlePollRequest(device=str(device))
    assert request.held and request.problem == ''
    assert device.read_bytes() == struct.pack('=i', 0)               # the kernel reads a binary s32
    assert os.readlink(f'/proc/self/fd/{request.fd}') == str(device)
    fd = request.fd
    request.release()
    assert not request.held and not os.path.exists(f'/proc/self/fd/{fd}')
    request.release()                                                 # twice is harmless
    assert idle_poll.current_limit(str(device)) == 0


def test_an_idle_poll_request_that_cannot_be_made_says_why_and_changes_nothing(tmp_path):
    path = str(tmp_path / 'missing' / 'cpu_dma_latency')
    request = IdlePollRequest(device=path)
    assert not request.held and 'No such file or directory' in request.problem
    assert not os.path.exists(path) and idle_poll.current_limit(path) is None


def test_a_resume_takes_the_idle_poll_request_only_once_the_run_has_started(tmp_path, monkeypatch):
    """A pause / resume while the sim still waits for the graph left the request held, and nothing
    dropped it while the graph stayed incomplete."""
    device = tmp_path / 'cpu_dma_latency'
    device.write_bytes(b'')
    monkeypatch.setattr(sim_node, 'IdlePollRequest', lambda: IdlePollRequest(device=str(device)))
    logger = types.SimpleNamespace(info=lambda text: None)
    node = types.SimpleNamespace(lockstep=True, paused=False, accepting=False, idle_poll=True, idle_request=None,
                                 idle_poll_logged=False, obs=types.SimpleNamespace(t=0.0),
                                 get_logger=lambda: logger, _step_if_complete=lambda: None)
    node._poll_idle_cpus = types.MethodType(sim_node.SimNode._poll_idle_cpus, node)
    for data in (True, False):
        sim_node.SimNode._on_pause(node, SetBool.Request(data=data), SetBool.Response())
    assert node.idle_request is None                      # still waiting for the graph
    node.accepting = True                                 # the run has started
    for data in (True, False):
        sim_node.SimNode._on_pause(node, SetBool.Request(data=data), SetBool.Response())
    assert node.idle_request is not None and node.idle_request.held
    sim_node.SimNode._on_pause(node, SetBool.Request(data=True), SetBool.Response())
    assert node.idle_request is None
