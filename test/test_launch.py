"""scripts/launch.sh end to end: clean stop on Ctrl-C / SIGTERM / SIGHUP, no orphan node on any
other end of the script, and the lock-step graph run equals the in-process closed loop."""
import os
import re
import shutil
import signal
import subprocess
import time
from pathlib import Path

import numpy as np
import pytest
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from std_msgs.msg import Bool

from graph_harness import (EXECUTABLES, NEEDS_LIBX11, ROOT, Graph, Probe, assert_stopped_cleanly, fake_ros2,
                           new_domain, ros_env, wait_until)
from hexapod_hormone.core.legs import LEGS
from hexapod_hormone.nodes.damage_hold import WAIT_S
from hexapod_hormone.nodes.interface import LATCHED
from hexapod_hormone.core.config import load_config
from hexapod_hormone.core.record import COLUMNS
from hexapod_hormone.experiments.closed_loop import ClosedLoop
from hexapod_hormone.experiments.summary import load_record


EXECUTABLE_NAMES = {'sim_node', 'cpg_node', 'hormone_node', 'damage_injector', 'recorder'}


def rows_with_r2_disabled(record):
    """Complete rows of a record being written in which R2 is disabled."""
    column = COLUMNS.index('enabled_R2')
    try:
        rows = record.read_text().splitlines()[1:-1]   # the last line may be half written
    except FileNotFoundError:
        return 0
    return sum(1 for row in rows if row.split(',')[column] == '0.0')


def process_alive(pid):
    try:
        with open(f'/proc/{pid}/stat') as f:
            return f.read().split()[2] != 'Z'
    except FileNotFoundError:
        return False


@pytest.mark.parametrize('how,runner', [('ctrl-c', 'exe'), ('sigterm', 'exe'), ('sighup', 'exe'),
                                        ('ctrl-c', 'ros2 run'), ('sigterm', 'ros2 run')])
def test_stop_ends_every_process_within_5_s_with_exit_0_and_a_complete_record(tmp_path, how, runner):
    env = fake_ros2(tmp_path / 'ros2') if runner == 'ros2 run' else None
    graph = Graph(tmp_path / 'run', '--duration', '0', '--damage', '2:R2', env=env)
    probe = Probe(graph.domain)
    clock = probe.collect(Clock, '/clock', QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE))
    r2 = probe.collect(Bool, '/hexapod/R2/enabled', LATCHED)
    try:
        assert probe.spin_until(lambda: clock and clock[-1].clock.sec >= 3 and r2 and not r2[-1].data,
                                timeout=60), graph.log('hexapod_sim')
        # let a few steps with R2 disabled be recorded: the recorder may match the injector a second
        # or more after the simulator did (seen in the ros2 run cases), and its lock-step rows wait for it
        assert wait_until(lambda: rows_with_r2_disabled(tmp_path / 'run' / 'record.csv') >= 5, timeout=30), \
            graph.log('recorder')
        probe.spin_until(lambda: False, timeout=0.3)          # past the queued samples: the sim's step now
        reached = clock[-1].clock.sec + clock[-1].clock.nanosec * 1e-9
    finally:
        probe.close()
    children = graph.children()
    assert len(children) >= (20 if env else 10)  # sim, six CPGs, gland, injector, recorder (+ ros2 run each)
    start = time.monotonic()
    if how == 'ctrl-c':  # a terminal sends SIGINT to the whole foreground process group
        os.killpg(graph.proc.pid, signal.SIGINT)
        code = graph.wait(timeout=10)
    else:  # a supervisor's SIGTERM, or the SIGHUP of a closed terminal or a lost ssh session
        code = graph.interrupt(signal.SIGTERM if how == 'sigterm' else signal.SIGHUP)
    assert time.monotonic() - start <= 5.0
    assert code == 0, graph.output
    assert not [pid for pid in children if process_alive(pid)]
    assert ('executables via ros2 run' in graph.output) == bool(env), graph.output
    record = load_record(tmp_path / 'run' / 'record.csv')
    t = record['t']
    assert t.size and t[0] == 0.0 and t[-1] >= 3.0, graph.output + graph.log('recorder')   # seen once in ~200: no row
    assert np.allclose(np.diff(t), 0.1)  # every step up to the last one, none missing
    # up to the step the run had reached when it was stopped (the recorder trails /clock by a few
    # steps; a record that stopped growing early would end seconds before it)
    assert t[-1] >= reached - 1.0, (reached, t[-1])
    disabled = t[record['enabled_R2'] == 0.0]  # the injector acts on /clock, a few steps after 2 s;
    # the recorder places the change by the odometry it has received (at most a step early)
    assert record['enabled_R2'][0] == 1.0 and disabled.size and disabled[0] >= 1.9 and disabled[-1] == t[-1], \
        graph.output
    assert (tmp_path / 'run' / 'summary.png').stat().st_size > 10_000


@pytest.mark.parametrize('how', ['SIGUSR1', 'closed output'])
def test_any_other_end_of_launch_sh_still_stops_every_node_within_5_s(tmp_path, how):
    """An untrapped signal (SIGUSR1) ends bash as an error would (set -e, or the unbound variable
    once seen), and so does a write to its output once the reader is gone (SIGPIPE: a crashed
    caller; the benchmark's once left nine nodes running). Its EXIT trap must still stop the nodes,
    or they run on as orphans."""
    graph = Graph(tmp_path / 'run', '--duration', '0', '--damage', 'none')
    probe = Probe(graph.domain)
    clock = probe.collect(Clock, '/clock', QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE))
    try:
        assert probe.spin_until(lambda: clock and clock[-1].clock.sec >= 1, timeout=60), graph.log('hexapod_sim')
    finally:
        probe.close()
    children = graph.children()
    assert len(children) >= 10
    start = time.monotonic()
    if how == 'SIGUSR1':
        assert graph.interrupt(signal.SIGUSR1) == -signal.SIGUSR1, graph.output
        assert 'ended by an error or an unexpected signal; stopped every node' in graph.output
    else:
        graph.proc.stdout.close()   # the recorder's status line goes there, and launch.sh's messages
        wait_until(lambda: graph.proc.poll() is not None, timeout=10)
        assert graph.proc.returncode == -signal.SIGPIPE
    wait_until(lambda: not any(process_alive(pid) for pid in children), timeout=10)
    assert time.monotonic() - start <= 5.0
    assert not [pid for pid in children if process_alive(pid)]


def test_the_stop_handler_leaves_the_monitoring_loops_variables_alone():
    """``stop_all`` is launch.sh's Ctrl-C / SIGTERM trap, so it can run in the middle of the loop that
    watches the nodes, which iterates with ``i``. It once set ``i`` to its own counter, and launch.sh
    died with "pids[$i]: unbound variable" and exit 1 (seen in 1 of about 100 stops)."""
    functions = ''.join(launch_function(name) for name in ('alive', 'add_tree', 'stop_all'))
    script = f'set -euo pipefail\npids=(); i=3; pid=7\n{functions}stop_all\necho "$i $pid $stopping"\n'
    result = subprocess.run(['bash', '-c', script], capture_output=True, text=True, timeout=30)
    assert result.returncode == 0 and result.stdout.split() == ['3', '7', '1'], result.stderr


def launch_function(name):
    """The text of one of launch.sh's shell functions (from ``name() {`` to the closing brace)."""
    text = (ROOT / 'scripts' / 'launch.sh').read_text()
    start = text.index(f'{name}() {{')
    return text[start:text.index('\n}\n', start) + 3]


def test_alive_tells_a_running_process_from_a_zombie_and_a_gone_one(tmp_path):
    """launch.sh's ``alive`` reads /proc/PID/stat with shell builtins only (PATH is empty here: with a
    ``ps`` per call the monitoring loop took a quarter of a core); a process whose name holds ") Z "
    must not fool its parsing, and a zombie (dead, not yet reaped) is not alive."""
    odd = tmp_path / 'x) Z y'
    odd.write_bytes(open(shutil.which('sleep'), 'rb').read())
    odd.chmod(0o755)
    running = subprocess.Popen([str(odd), '30'])
    zombie = subprocess.Popen(['sleep', '30'])
    gone = subprocess.Popen(['true'])
    gone.wait()
    try:
        zombie.kill()
        wait_until(lambda: open(f'/proc/{zombie.pid}/stat').read().rsplit(') ', 1)[1][0] == 'Z', timeout=5)
        script = (f'set -euo pipefail\nPATH=/nonexistent\n{launch_function("alive")}'
                  f'for pid in {running.pid} {zombie.pid} {gone.pid}; do alive $pid && echo 1 || echo 0; done\n')
        result = subprocess.run(['bash', '-c', script], capture_output=True, text=True, timeout=30)
        assert result.stdout.split() == ['1', '0', '0'], result.stderr
    finally:
        running.kill()
        running.wait()
        zombie.wait()


@pytest.mark.parametrize('args,message', [
    (['--mechanism'], 'option --mechanism needs a value'),
    (['--duration', '.'], "--duration must be a number of seconds (0 = until Ctrl-C), got '.'"),
    (['--duration', '1.2.3'], "got '1.2.3'"),
    (['--bogus'], 'unknown option --bogus'),
    (['--mechanism', 'walk'], "mechanism: 'walk' is not one of ahm, iahm, tripod"),
    (['--record', '/proc/no/record.csv'], 'cannot create'),
    (['--duration', '5', '--damage', '2:R2;7.5:'], 'damage at t = 7.5 s comes after the last recorded step of the '
                                                   'run (t = 4.9 s for --duration 5)'),
    (['--duration', '6', '--damage', '6:R2'], 'damage at t = 6 s comes after the last recorded step'),   # never recorded
    (['--duration', '0.15'], '--duration 0.15 s is shorter than two control steps (0.2 s)'),
    (['--domain-id', 'abc'], "the domain id must be an integer from 0 to 232 (where Fast DDS' ports end), got 'abc'"),
    (['--domain-id', '999'], "got '999'"),
    (['--set', 'mechanism=ahm'], '--set mechanism: use --mechanism'),
    (['--set', 'damage.schedule=1:R2'], '--set damage.schedule: use --damage'),
    (['--gui'], 'gui: the PyBullet window needs an X display and DISPLAY is not set'),
])
def test_bad_launch_arguments_are_refused_with_exit_2_before_anything_starts(tmp_path, args, message):
    env = ros_env(new_domain())
    env.pop('DISPLAY', None)
    result = subprocess.run([str(ROOT / 'scripts' / 'launch.sh'), '--out', str(tmp_path / 'run'), *args],
                            env=env, capture_output=True, text=True, timeout=60)
    assert result.returncode == 2 and message in result.stderr, result.stdout + result.stderr
    assert not (tmp_path / 'run').exists() and 'Traceback' not in result.stderr


@NEEDS_LIBX11
def test_gui_on_a_display_without_an_x_server_is_refused_before_anything_starts(tmp_path):
    """DISPLAY set, nothing listening there: PyBullet ended the sim node, leaving a run folder with a
    header-only record."""
    env = ros_env(new_domain())
    env['DISPLAY'] = ':87'
    result = subprocess.run([str(ROOT / 'scripts' / 'launch.sh'), '--out', str(tmp_path / 'run'), '--gui'],
                            env=env, capture_output=True, text=True, timeout=60)
    assert result.returncode == 2, result.stdout + result.stderr
    assert 'launch.sh: gui: cannot connect to the X display DISPLAY=:87' in result.stderr
    assert not (tmp_path / 'run').exists()


@pytest.mark.parametrize('out,record,message', [
    ('afile', 'new/deep/x.csv', 'cannot create the run folder afile'),          # --out is a file
    ('run', 'afile/x.csv', 'cannot create afile for --record'),
])
def test_a_run_folder_that_cannot_be_made_leaves_no_folder_behind(tmp_path, out, record, message):
    """--record's folders were made before the run folder failed, and stayed."""
    (tmp_path / 'afile').write_text('kept\n')
    result = subprocess.run([str(ROOT / 'scripts' / 'launch.sh'), '--out', out, '--record', record], cwd=tmp_path,
                            env=ros_env(new_domain()), capture_output=True, text=True, timeout=60)
    assert result.returncode == 2 and message in result.stderr, result.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ['afile'] and (tmp_path / 'afile').read_text() == 'kept\n'


@pytest.mark.parametrize('args', [[], ['--record', 'new/sub/record.csv']])
def test_a_refused_value_leaves_no_folder_behind(tmp_path, args):
    """The run folder (default ./runs/<date>-<mechanism>) and a --record's folders were created
    before the parameters were checked."""
    result = subprocess.run([str(ROOT / 'scripts' / 'launch.sh'), *args, '--seed', 'x'], cwd=tmp_path,
                            env=ros_env(new_domain()), capture_output=True, text=True, timeout=60)
    assert result.returncode == 2 and "seed" in result.stderr, result.stderr
    assert not list(tmp_path.iterdir())


def test_a_stop_during_the_parameter_check_leaves_nothing_behind(tmp_path):
    """Before the nodes start, a SIGTERM ended bash at once and left its merged parameters file in
    TMPDIR."""
    (tmp_path / 'tmp').mkdir()
    env = {**ros_env(new_domain()), 'TMPDIR': str(tmp_path / 'tmp')}
    proc = subprocess.Popen([str(ROOT / 'scripts' / 'launch.sh'), '--out', str(tmp_path / 'run')], env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, start_new_session=True)

    def checking():
        out = subprocess.run(['pgrep', '-P', str(proc.pid), '-f', 'hexapod_hormone.core.config'],
                             capture_output=True, text=True).stdout
        return bool(out.split())
    deadline = time.monotonic() + 30
    while not checking() and time.monotonic() < deadline:   # it runs for about 0.3 s: look often
        time.sleep(0.005)
    assert proc.poll() is None, 'the parameter check was not seen running'
    proc.send_signal(signal.SIGTERM)
    out, _ = proc.communicate(timeout=30)
    assert proc.returncode == 143, out
    assert not list((tmp_path / 'tmp').iterdir()) and not (tmp_path / 'run').exists(), out


def test_an_out_that_holds_a_run_is_refused_and_left_as_it_was(tmp_path):
    (tmp_path / 'run' / 'logs').mkdir(parents=True)
    (tmp_path / 'run' / 'logs' / 'hexapod_sim.log').write_text('kept\n')
    result = subprocess.run([str(ROOT / 'scripts' / 'launch.sh'), '--out', str(tmp_path / 'run'),
                             '--record', str(tmp_path / 'other.csv')],
                            env=ros_env(new_domain()), capture_output=True, text=True, timeout=60)
    assert result.returncode == 2 and 'already holds a run (params.yaml, logs/)' in result.stderr, result.stderr
    assert [p.name for p in (tmp_path / 'run').rglob('*')] == ['logs', 'hexapod_sim.log']
    assert not (tmp_path / 'other.csv').exists()


@pytest.mark.parametrize('case', ['config file', 'short default'])
def test_a_config_files_values_stand_and_the_default_damage_fits_a_short_run(tmp_path, case):
    """launch.sh used to --set its own defaults (iahm, damage at 30 s) over a --config file's values;
    and its default damage at 30 s refused any run shorter than that."""
    args = ['--duration', '2']
    if case == 'config file':
        text = (ROOT / 'config' / 'hexapod.yaml').read_text()
        text = text.replace('mechanism: iahm', 'mechanism: ahm').replace('schedule: ""', 'schedule: "1:L1"')
        (tmp_path / 'mine.yaml').write_text(text)
        args += ['--config', str(tmp_path / 'mine.yaml')]
    graph = Graph(tmp_path / 'run', *args)
    assert graph.wait(timeout=120) == 0, graph.output
    mechanism, damage, legs = ('ahm', '1:L1', ['L1']) if case == 'config file' else ('iahm', '1:R2,L3', ['R2', 'L3'])
    assert f"launch.sh: {mechanism}, lockstep, duration 2s, damage '{damage}'" in graph.output
    assert 'recording to ' in graph.log('recorder') and 'until t = 2 s' in graph.log('recorder')
    config = load_config(tmp_path / 'run' / 'params.yaml')
    assert (config.mechanism, config.damage.schedule) == (mechanism, damage)
    modes = {p.name: p.stat().st_mode & 0o777 for p in (tmp_path / 'run').iterdir() if p.is_file()}
    assert len(set(modes.values())) == 1, modes     # params.yaml is not private (mktemp's 0600)
    record = load_record(tmp_path / 'run' / 'record.csv')
    for leg in LEGS:
        assert list(record[f'enabled_{leg}'][record['t'] >= 1.0 - 1e-9]) == [0.0 if leg in legs else 1.0] * 10


def started_nodes(pid):
    """launch.sh's children that run one of the package's executables (a fork still running bash,
    or the config check's python, is not one)."""
    try:
        with open(f'/proc/{pid}/task/{pid}/children') as f:
            children = f.read().split()
    except (FileNotFoundError, ProcessLookupError):
        return []
    nodes = []
    for child in children:
        try:
            with open(f'/proc/{child}/cmdline', 'rb') as f:
                argv = f.read().split(b'\0')
        except (FileNotFoundError, ProcessLookupError):   # gone between the listing and the read
            continue
        if any(Path(arg.decode()).name in EXECUTABLE_NAMES for arg in argv[:2]):
            nodes.append(child)
    return nodes


@pytest.mark.parametrize('sig,started', [(signal.SIGTERM, 1), (signal.SIGTERM, 6), (signal.SIGHUP, 9),
                                         ('ctrl-c', 3)])
def test_a_stop_while_the_processes_start_still_stops_every_one(tmp_path, sig, started):
    """A stop trapped while launch.sh still started its processes stopped those it knew of, then
    went on starting the rest, which ran on as orphans (or, between a fork and the line recording
    its PID, launch.sh waited for good)."""
    graph = Graph(tmp_path / 'run', '--duration', '0', '--damage', 'none')
    assert wait_until(lambda: len(started_nodes(graph.proc.pid)) >= started, timeout=30)   # the stop it is named for
    start = time.monotonic()
    if sig == 'ctrl-c':
        os.killpg(graph.proc.pid, signal.SIGINT)
    else:
        graph.proc.send_signal(sig)
    assert graph.wait(timeout=10) == 0, graph.output
    wait_until(lambda: not graph.children(), timeout=5)
    assert time.monotonic() - start <= 5.0 and not graph.children(), graph.output


def test_an_existing_record_is_never_overwritten(tmp_path):
    (tmp_path / 'run').mkdir()
    (tmp_path / 'run' / 'record.csv').write_text('kept\n')
    result = subprocess.run([str(ROOT / 'scripts' / 'launch.sh'), '--out', str(tmp_path / 'run')],
                            env=ros_env(new_domain()), capture_output=True, text=True, timeout=60)
    assert result.returncode == 2 and 'exists and a record is never overwritten' in result.stderr
    assert [p.name for p in (tmp_path / 'run').iterdir()] == ['record.csv']
    assert (tmp_path / 'run' / 'record.csv').read_text() == 'kept\n'


def test_lockstep_graph_run_equals_the_in_process_run(tmp_path):
    duration = 20.0
    # non-default values in every section: a node that ignored its key would diverge from the runner
    overrides = ['sim.motor_noise_rad=0.002', 'hormone.mi_gain=0.16', 'hormone.gamma=0.002', 'cpg.bias=0.001',
                 'receptors.slot_steps=15', 'hormone.contact_signal=binary', 'sim.foot_friction=1.4']
    # scheduled damage and restore land at exactly their steps (the sim and gland hold for them)
    graph = Graph(tmp_path / 'run', '--duration', str(duration), '--damage', '8:R2,L3;14:', '--seed', '3',
                  *[arg for item in overrides for arg in ('--set', item)])
    assert graph.wait(timeout=240) == 0, graph.output
    record = load_record(tmp_path / 'run' / 'record.csv')
    config = load_config(tmp_path / 'run' / 'params.yaml')
    flat = config.to_flat()          # the options reached the graph's parameters (else both sides ran defaults)
    assert config.seed == 3 and config.damage.schedule == '8:R2,L3;14:'
    for item in overrides:
        key, value = item.split('=')
        assert str(flat[key]) == value, key
    loop = ClosedLoop(config)
    expected = loop.run(duration).array()
    loop.close()
    steps = int(round(duration / config.control_period))
    assert len(record['t']) >= steps
    # every column bit for bit but t: the record's comes from the odometry stamp's integer
    # nanoseconds, the runner's from step x control period
    column = {name: expected[:, COLUMNS.index(name)] for name in COLUMNS}
    assert np.allclose(record['t'][:steps], column['t'], rtol=0, atol=1e-9)
    differ = [name for name in COLUMNS[1:] if not np.array_equal(record[name][:steps], column[name])]
    assert not differ, differ
    assert list(np.nonzero(np.diff(column['enabled_R2']))[0] + 1) == [80, 140]
    assert np.ptp(column['x']) > 0.1 and len(set(column['MI_L1'])) > 5  # it walked and adapted


def test_realtime_mode_follows_the_wall_clock(tmp_path):
    graph = Graph(tmp_path / 'run', '--duration', '4', '--timing', 'realtime', '--damage', 'none')
    assert graph.wait(timeout=60) == 0, graph.output
    # the sim's own account, from the first tick with all six commands: lateness of each tick
    # against its period, and the periods the timer skipped (a stall longer than a period)
    late = re.search(r'tick lateness over (\d+) ticks: p50 ([-\d.]+) ms, p99 ([-\d.]+) ms, max [-\d.]+ ms; '
                     r'(\d+) periods missed', graph.log('hexapod_sim'))
    assert late, graph.log('hexapod_sim')
    ticks, p50, missed = int(late[1]), float(late[2]), int(late[4])
    assert ticks >= 35 and abs(p50) < 20.0  # 10 Hz on the wall clock; lock-step would not tick at all
    assert 0 <= missed < ticks
    record = load_record(tmp_path / 'run' / 'record.csv')
    assert len(record['t']) == 40
    assert record['H_C'].max() > 0.05 and np.ptp(record['x']) > 0.01  # the gland and CPGs took part


def chain_without_injector(folder, schedule):
    """The sim, the gland and the six CPG nodes with ``damage.schedule`` and no damage injector:
    (domain, their logs (sim first, gland second), their processes)."""
    domain = new_domain()
    params = str(ROOT / 'config' / 'hexapod.yaml')
    commands = [['sim_node'], ['hormone_node'], *[['cpg_node', '-p', f'leg:={leg}'] for leg in LEGS]]
    logs = [folder / f'{i}.log' for i in range(len(commands))]
    procs = [subprocess.Popen([str(EXECUTABLES / c[0]), '--ros-args', '--params-file', params,
                               '-p', f'damage.schedule:={schedule}', *c[1:]], env=ros_env(domain),
                              stdout=open(log, 'w'), stderr=subprocess.STDOUT) for c, log in zip(commands, logs)]
    return domain, logs, procs


def test_the_held_step_of_a_scheduled_damage_repeats_its_clock_for_an_injector_that_joins_late(tmp_path):
    """/clock is volatile: an injector whose subscription matched after the simulator published the
    scheduled step learns the step from the /clock the simulator repeats while it holds (there is no
    injector here, so the hold lasts its 2 s). The step, t = 40 s, comes late enough for this test's
    own reader to have matched /clock before it (at 13x the sim once reached 20 s first)."""
    domain, logs, procs = chain_without_injector(tmp_path, '40:R2')
    probe = Probe(domain)
    clock = []   # (arrival, sim time)

    def on_clock(msg):
        clock.append((time.monotonic(), msg.clock.sec + msg.clock.nanosec * 1e-9))
    probe.node.create_subscription(Clock, '/clock', on_clock, QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE))
    try:
        # the hold ends after 2 s (no injector here) and the run goes on
        assert probe.spin_until(lambda: clock and clock[-1][1] > 40.05, timeout=60), logs[0].read_text()
        assert clock[0][1] < 40.0                    # this reader matched before the hold
        held = [arrival for arrival, t in clock if t == 40.0]
        held = [arrival for arrival in held if arrival <= held[0] + 2.0]   # the first 2 s of t = 40
        # repeated every 0.25 s while the step is held; without, the 2 s hold is one gap between
        # the /clock at its start and the one at its end
        gaps = np.diff(held)
        assert len(held) >= 3 and gaps.max() < 1.0, (len(held), gaps.round(2).tolist())
    finally:
        probe.close()
        for p in procs:
            p.send_signal(signal.SIGINT)
        assert_stopped_cleanly({i: p.wait(timeout=10) for i, p in enumerate(procs)},
                               {i: log.read_text() for i, log in enumerate(logs)})


def test_scheduled_damage_without_an_injector_holds_two_seconds_then_goes_on(tmp_path):
    """The simulator and the gland hold the scheduled step for the injector's enabled samples; with
    no injector running each gives up after 2 s (on the wall clock: sim time stands still)."""
    domain, logs, procs = chain_without_injector(tmp_path, '1:R2')
    probe = Probe(domain)
    clock = probe.collect(Clock, '/clock', QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE))
    gave_up = re.compile(r'\[(\d+\.\d+)\] \[(hexapod_sim|hormone_gland)\]: scheduled damage .* not applied by damage_injector')
    try:
        assert probe.spin_until(lambda: clock and clock[-1].clock.sec >= 2, timeout=60), logs[0].read_text()
        sim, gland = (gave_up.search(log.read_text()) for log in logs[:2])
        assert sim and gland, (logs[0].read_text(), logs[1].read_text())
        assert float(gland[1]) - float(sim[1]) >= WAIT_S - 0.3  # the gland's hold starts as the sim's ends
    finally:
        probe.close()
        for p in procs:
            p.send_signal(signal.SIGINT)
        assert_stopped_cleanly({i: p.wait(timeout=10) for i, p in enumerate(procs)},
                               {i: log.read_text() for i, log in enumerate(logs)})
