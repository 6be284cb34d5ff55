"""The executables' entry pattern (nodes/entry.py): exit codes and the shutdown deadline."""
import signal
import subprocess
import sys
import time
import warnings

import pytest

from graph_harness import EXECUTABLES, ROOT, new_domain, ros_env, stopped_cleanly

# A node whose teardown takes ``hang`` s, run through entry.run with a 0.5 s deadline; after run()
# returns the script stays alive 1 s more, so a watchdog left armed would still fire. ``in_rcl``
# puts the wait where Fast DDS hangs: in C, under rclpy's own destroy_node (the node handle's
# destroy_when_not_in_use); otherwise in Python, in the node's override.
SCRIPT = '''
import functools, sys, time, types
from rclpy.node import Node
from hexapod_hormone.nodes import entry

class Slow(Node):
    def destroy_node(self):
        if {in_rcl}:
            self._Node__node = types.SimpleNamespace(destroy_when_not_in_use=functools.partial(time.sleep, {hang}))
        else:
            time.sleep({hang})
        return super().destroy_node()

entry.SHUTDOWN_DEADLINE_S = 0.5
code = entry.run(lambda: Slow('slow_teardown'), done=lambda node: True)
time.sleep(1.0)
sys.exit(code)
'''


def slow_teardown(hang, in_rcl=False):
    return subprocess.run([sys.executable, '-c', SCRIPT.format(hang=hang, in_rcl=in_rcl)], cwd=ROOT,
                          env=ros_env(new_domain()), capture_output=True, text=True, timeout=20)


@pytest.mark.parametrize('hang,code,watchdog', [(0.0, 0, False), (30.0, 1, True)])
def test_a_teardown_past_the_deadline_ends_the_process_and_says_where(hang, code, watchdog):
    start = time.monotonic()
    done = slow_teardown(hang)
    assert done.returncode == code, done.stderr
    assert time.monotonic() - start < 10
    assert ('Timeout (0:00:00.500000)!' in done.stderr) is watchdog
    assert ('in destroy_node' in done.stderr) is watchdog


@pytest.mark.parametrize('in_rcl,accepted', [(True, True), (False, False)])
def test_the_stop_tests_let_only_a_hang_inside_rclpy_destroy_node_pass(in_rcl, accepted):
    """graph_harness.stopped_cleanly on the watchdog's real output: exit 1 passes (with a warning)
    only when the main thread hung in C under rclpy's destroy_node, as in the Fast DDS deadlock."""
    done = slow_teardown(30.0, in_rcl)
    assert done.returncode == 1, done.stderr
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter('always')
        assert stopped_cleanly('slow_teardown', 1, done.stderr, deadline=0.5) is accepted
        assert not stopped_cleanly('slow_teardown', 1, done.stderr)    # another deadline's timeout
        assert not stopped_cleanly('slow_teardown', 2, done.stderr)
        assert stopped_cleanly('slow_teardown', 0, '')
    assert len(caught) == accepted


# The executor each node spins on: the events executor, or the classic one when asked for or when
# this rclpy has none (``rclpy.experimental`` made unimportable).
EXECUTOR_SCRIPT = '''
import sys
if {hide}:
    sys.modules['rclpy.experimental'] = None
from rclpy.node import Node
from hexapod_hormone.nodes import entry

def done(node):
    print('executor', type(entry_executor[0]).__name__, flush=True)
    return True

entry_executor = []
make = entry._executor
entry._executor = lambda node: entry_executor.append(make(node)) or entry_executor[0]
sys.exit(entry.run(lambda: Node('executor_probe'), done=done))
'''


@pytest.mark.parametrize('hide,env,expected,warned', [
    (False, {}, 'EventsExecutor', False),
    (False, {'HEXAPOD_EXECUTOR': 'single'}, 'SingleThreadedExecutor', False),
    (True, {}, 'SingleThreadedExecutor', True)])
def test_the_events_executor_or_the_classic_one(hide, env, expected, warned):
    done = subprocess.run([sys.executable, '-c', EXECUTOR_SCRIPT.format(hide=hide)], cwd=ROOT,
                          env={**ros_env(new_domain()), **env}, capture_output=True, text=True, timeout=20)
    assert done.returncode == 0, done.stderr
    assert f'executor {expected}' in done.stdout
    assert ('has no rclpy.experimental.EventsExecutor' in done.stderr) is warned


@pytest.mark.parametrize('exe', ['sim_node', 'cpg_node', 'hormone_node', 'damage_injector', 'recorder'])
@pytest.mark.parametrize('sig', [signal.SIGINT, signal.SIGTERM])
def test_a_signal_while_the_executable_still_imports_ends_it_quietly(exe, sig, tmp_path):
    """Right after the entry point installs its handlers the node's module (numpy, rclpy, PyBullet:
    about 0.5 s) is still being imported; a Ctrl-C there used to end it with a KeyboardInterrupt
    traceback and exit code -2."""
    args = ['--out', str(tmp_path / 'r.csv')] if exe == 'recorder' else []
    proc = subprocess.Popen([str(EXECUTABLES / exe), *args, '--ros-args', '-p', 'leg:=L1'], env=ros_env(new_domain()),
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    # nodes/console.py's handlers first (SIGHUP's, which Python itself does not install, is the last of
    # them): on a loaded machine that can take longer than the fixed 0.1 s this test used to wait
    deadline = time.monotonic() + 10
    while not catches(proc.pid, signal.SIGHUP) and time.monotonic() < deadline:
        time.sleep(0.002)
    proc.send_signal(sig)
    out, _ = proc.communicate(timeout=20)
    assert proc.returncode == 0 and 'Traceback' not in out, out
    assert 'hexapod_' not in out and 'cpg_L1' not in out, out          # it was still importing: no node yet


def catches(pid, sig):
    """Whether process ``pid`` has a handler installed for ``sig`` (its /proc status SigCgt mask)."""
    try:
        with open(f'/proc/{pid}/status') as f:
            mask = next(int(line.split()[1], 16) for line in f if line.startswith('SigCgt:'))
    except (OSError, StopIteration):
        return False
    return bool(mask >> (sig - 1) & 1)


@pytest.mark.parametrize('exe,args,message', [
    ('damage_injector', ['--ros-args', '-p', 'damage.schedule:=2:R2;4:'],
     'needs YAML quotes inside the shell\'s, e.g. -p "damage.schedule:=\'90:R2,L3\'"'),
    ('recorder', ['--out', '/proc/no/such/record.csv'], 'cannot write --out /proc/no/such/record.csv'),
    ('sim_node', ['--ros-args', '-p', 'sim.servo_rate:=500.0'],
     'sim.servo_rate 500.0 x physics step 0.00416667 s = 2.08333: a motor cannot close more than'),
])
def test_arguments_the_node_cannot_use_end_it_with_exit_2_and_the_reason(exe, args, message):
    done = subprocess.run([str(EXECUTABLES / exe), *args], env=ros_env(new_domain()), capture_output=True, text=True,
                          timeout=30)
    assert done.returncode == 2 and message in done.stderr, done.stderr
    assert 'Traceback' not in done.stderr
