"""Start real node processes and look at them through rclpy, each graph on its own DDS domain.

``scripts/test.sh`` exports ROS_DOMAIN_ID; a run's graphs use the nine domains above it, so
concurrent runs (other PIDs, other blocks of ten) never see each other.
"""
import ctypes.util
import datetime
import itertools
import os
import re
import signal
import subprocess
import sys
import time
import warnings
from pathlib import Path

import pytest
import rclpy
from rclpy.executors import SingleThreadedExecutor

from hexapod_hormone.nodes.entry import SHUTDOWN_DEADLINE_S

ROOT = Path(__file__).resolve().parents[1]


def _executables():
    """Where the node executables are: this checkout's .venv (scripts/test.sh), else the install
    that ament finds (``colcon test`` in a ROS workspace: <prefix>/lib/hexapod_hormone)."""
    venv = ROOT / '.venv' / 'bin'
    if (venv / 'sim_node').exists():
        return venv
    from ament_index_python.packages import get_package_prefix
    return Path(get_package_prefix('hexapod_hormone')) / 'lib' / 'hexapod_hormone'


EXECUTABLES = _executables()
COLCON = ROOT / '.venv' / 'bin' / 'colcon' if (ROOT / '.venv' / 'bin' / 'colcon').exists() else 'colcon'
_domains = itertools.count()
# A DISPLAY with no X server behind it is refused only where libX11 is there to ask (sim/display.py);
# elsewhere PyBullet's GUI would try it and end the process.
NEEDS_LIBX11 = pytest.mark.skipif(ctypes.util.find_library('X11') is None, reason='no libX11 to ask the X server')


def wait_until(predicate, timeout):
    """Poll ``predicate`` every 50 ms until it holds or ``timeout`` s have passed; returns whether it holds."""
    deadline = time.monotonic() + timeout
    while not predicate() and time.monotonic() < deadline:
        time.sleep(0.05)
    return bool(predicate())


def new_domain():
    """The next domain of this run's block (ROS_DOMAIN_ID + 1 .. + 9, cycling: graphs run one after
    another and are stopped before the next starts)."""
    base = int(os.environ.get('ROS_DOMAIN_ID', '10'))
    if not 0 <= base <= 223:   # Fast DDS refuses domains above 232 (its UDP ports would pass 65535)
        raise ValueError(f'ROS_DOMAIN_ID={base}: the graph tests need {base + 1}..{base + 9} <= 232')
    return base + 1 + next(_domains) % 9


def ros_env(domain):
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain), PYTHONUNBUFFERED='1')
    env.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    return env


def teardown_hang(deadline=SHUTDOWN_DEADLINE_S):
    """What entry.run's shutdown watchdog prints when Fast DDS 2.14 deadlocks as rclpy's
    destroy_node tears the DDS participant down (README, "Fast DDS 2.14 can deadlock"): its
    timeout, then the main thread's innermost frame, in rclpy's destroy_node itself."""
    return re.compile(re.escape(f'Timeout ({datetime.timedelta(seconds=deadline)})!') +
                      r'\nThread 0x[0-9a-f]+ \(most recent call first\):\n'
                      r'  File "[^"\n]*/rclpy/node\.py", line \d+ in destroy_node\n')


def stopped_cleanly(name, code, output, deadline=SHUTDOWN_DEADLINE_S):
    """Whether a node that got SIGINT or SIGTERM ended as entry.run promises: exit code 0, or the
    one documented exception, code 1 from the watchdog after the teardown hung inside rclpy's
    destroy_node (3 in 2,530 node stops of whole graphs stopped at once, 2026-12-13). That
    upstream race is reported as a warning; any other code, or a hang anywhere else, is a failure."""
    if code == 1 and teardown_hang(deadline).search(output):
        warnings.warn(f'{name}: Fast DDS hung in destroy_node at its stop; the watchdog ended it (exit 1)')
        return True
    return code == 0


def assert_stopped_cleanly(codes, outputs):
    """``stopped_cleanly`` for every process of ``codes`` ({name: exit code}) and ``outputs``
    ({name: its output}); the failure carries the whole output of each that did not (an assertion
    message would be cut to a few hundred characters)."""
    failed = {name: code for name, code in codes.items() if not stopped_cleanly(name, code, outputs[name])}
    if failed:
        pytest.fail('\n'.join(f'--- {name} exited {code}:\n{outputs[name]}' for name, code in failed.items()))


STARTED = []   # every Graph of this test session (conftest.py kills the ones a test leaves running)


def running_graphs():
    return [g for g in STARTED if g.proc.poll() is None]


class Graph:
    """``scripts/launch.sh`` as a subprocess in its own process group."""

    def __init__(self, out, *args, domain=None, env=None):
        self.domain = domain or new_domain()
        self.out = Path(out)
        cmd = [str(ROOT / 'scripts' / 'launch.sh'), '--out', str(self.out), '--domain-id', str(self.domain), *args]
        # SIGINT back to its default, as under a terminal: a shell started with SIGINT ignored (a
        # background CI job) could not trap it, and launch.sh's Ctrl-C handling is under test
        self.proc = subprocess.Popen(cmd, env={**ros_env(self.domain), **(env or {})}, stdout=subprocess.PIPE,
                                     stderr=subprocess.STDOUT, text=True, start_new_session=True,
                                     preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
        STARTED.append(self)

    def log(self, name):
        path = self.out / 'logs' / f'{name}.log'
        return path.read_text() if path.exists() else ''

    def children(self):
        """PIDs of the processes in the graph's process group, except launch.sh itself."""
        out = subprocess.run(['pgrep', '-g', str(self.proc.pid)], capture_output=True, text=True).stdout
        return [int(pid) for pid in out.split() if int(pid) != self.proc.pid]

    def pid_of(self, pattern):
        out = subprocess.run(['pgrep', '-g', str(self.proc.pid), '-f', pattern], capture_output=True, text=True)
        pids = [int(pid) for pid in out.stdout.split() if int(pid) != self.proc.pid]
        assert len(pids) == 1, f'{pattern!r} matched {pids}'
        return pids[0]

    def interrupt(self, sig=signal.SIGINT):
        """Send ``sig`` to launch.sh, as a terminal or a supervisor would; returns its exit code."""
        self.proc.send_signal(sig)
        return self.wait(timeout=20)

    def wait(self, timeout):
        try:
            self.output, _ = self.proc.communicate(timeout=timeout)
        except subprocess.TimeoutExpired:
            alive = subprocess.run(['ps', '-o', 'pid,stat,etime,args', '-g', str(self.proc.pid)],
                                   capture_output=True, text=True).stdout
            exited = self.proc.poll()     # launch.sh itself may be gone while its nodes hold the pipe open
            self.kill()
            self.output, _ = self.proc.communicate()
            raise AssertionError(f'launch.sh (exit status {exited}) or its processes still running after '
                                 f'{timeout} s:\n{alive}\noutput:\n{self.output}') from None
        return self.proc.returncode

    def kill(self):
        """Last resort: kill the whole process group (launch.sh is its leader, so its nodes too,
        even once launch.sh itself has ended)."""
        try:
            os.killpg(self.proc.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
        self.proc.wait(timeout=5)
        if self.proc.stdout and not self.proc.stdout.closed:
            self.proc.stdout.close()


FAKE_ROS2 = """#!{python}
# The ros2 CLI as far as launch.sh uses it: `pkg prefix`, and `run`, which starts the executable as
# a child process, waits through Ctrl-C and forwards no signal (as in ros2/ros2cli#895).
import subprocess
import sys

PREFIX = {prefix!r}
args = sys.argv[1:]
if args == ['pkg', 'prefix', 'hexapod_hormone']:
    print(PREFIX)
    sys.exit(0)
if args[:2] == ['run', 'hexapod_hormone']:
    process = subprocess.Popen([PREFIX + '/lib/hexapod_hormone/' + args[2], *args[3:]])
    while process.returncode is None:
        try:
            process.communicate()
        except KeyboardInterrupt:
            pass
    sys.exit(process.returncode)
sys.exit('fake ros2: unsupported arguments %r' % args)
"""


def fake_ros2(base):
    """A PATH entry with a stand-in ``ros2`` whose package prefix holds this checkout's executables;
    returns the environment that puts it first on PATH."""
    prefix = base / 'prefix'
    (prefix / 'lib' / 'hexapod_hormone').mkdir(parents=True)
    for exe in ('sim_node', 'cpg_node', 'hormone_node', 'damage_injector', 'recorder'):
        (prefix / 'lib' / 'hexapod_hormone' / exe).symlink_to(EXECUTABLES / exe)
    (base / 'bin').mkdir()
    ros2 = base / 'bin' / 'ros2'
    ros2.write_text(FAKE_ROS2.format(python=sys.executable, prefix=str(prefix)))
    ros2.chmod(0o755)
    return {'PATH': f'{base / "bin"}:{os.environ["PATH"]}'}


class Probe:
    """An rclpy node in a context of its own, on ``domain``."""

    def __init__(self, domain, name='probe'):
        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=domain)
        self.node = rclpy.create_node(name, context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)

    def spin_until(self, predicate, timeout):
        """Spin until ``predicate()`` is true; returns whether it became true in time."""
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            if predicate():
                return True
            self.executor.spin_once(timeout_sec=0.05)
        return predicate()

    def topics(self):
        return dict(self.node.get_topic_names_and_types())

    def services(self):
        return dict(self.node.get_service_names_and_types())

    def call(self, srv_type, name, request, timeout=10.0):
        client = self.node.create_client(srv_type, name)
        try:
            assert client.wait_for_service(timeout_sec=timeout), f'service {name} not available'
            future = client.call_async(request)
            self.executor.spin_until_future_complete(future, timeout_sec=timeout)
            assert future.done(), f'no response from {name}'
            return future.result()
        finally:
            self.node.destroy_client(client)

    def collect(self, msg_type, topic, qos):
        """Subscribe and append every message to the returned list."""
        received = []
        self.node.create_subscription(msg_type, topic, received.append, qos)
        return received

    def close(self):
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)
