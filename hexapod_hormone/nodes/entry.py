"""The Jazzy entry-point pattern shared by every executable."""
import faulthandler
import os
import re
import signal
import sys

import rclpy
import yaml
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.signals import SignalHandlerOptions
from rclpy.task import Future

from .params import StartupError

# Fast DDS (2.14) can deadlock while it tears down a participant whose peers leave at the same time
# (3 in 2,530 node stops of whole graphs stopped at once): in rmw_destroy_node, set_listener(nullptr)
# spins holding the participant's mutex while a discovery callback waits for it (README). The main
# thread keeps the GIL there. Past this deadline faulthandler's watchdog, a C thread that needs no
# GIL, prints where the process hangs and ends it with exit code 1.
SHUTDOWN_DEADLINE_S = 3.0
# a clean stop: Ctrl-C, SIGTERM, and the hangup of a closed terminal (which reaches every process of
# its foreground group, so the nodes that scripts/launch.sh started as well as launch.sh)
STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)
# s: how often the spin loop looks at the stop flag and ``done``. Within a slice the executor runs
# every callback that comes without returning to the loop: the nine-node graph used 5 % less CPU
# per control step than with one ``spin_once`` per callback (14.1 vs 14.9 ms, 3 interleaved pairs).
SPIN_SLICE_S = 0.1
ARGUMENT_HINT = (' (a -p value holding ":" or ";" needs YAML quotes inside the shell\'s, e.g. '
                 '-p "damage.schedule:=\'90:R2,L3\'")')


def _executor(node):
    """rclpy's C++ events executor (far less overhead per callback than the Python one), or the
    classic single-threaded executor with ``HEXAPOD_EXECUTOR=single`` or on an rclpy that has no
    events executor (early Jazzy releases)."""
    if os.environ.get('HEXAPOD_EXECUTOR') != 'single':
        try:
            from rclpy.experimental import EventsExecutor
        except ImportError:
            node.get_logger().warn('this rclpy has no rclpy.experimental.EventsExecutor: '
                                   'using the single-threaded executor')
        else:
            return EventsExecutor(context=node.context)
    return SingleThreadedExecutor(context=node.context)


def run(make_node, args=None, done=None):
    """``rclpy.init``, build the node, spin it until SIGINT / SIGTERM / SIGHUP (or ``done(node)``), clean up.

    The signals only set a flag: the spin loop stops at the end of its slice and the node is
    destroyed before the context shuts down, so no callback ever publishes on a dead context and
    Ctrl-C prints no traceback. The loop spins in slices of ``SPIN_SLICE_S`` (on a future that
    never completes) because this rclpy's ``EventsExecutor.spin()`` never fires timers and burns a
    core. Returns the exit code: 0 on a normal or
    signalled stop, 2 when the node refused its parameters (the reason is printed). A teardown
    that hangs past ``SHUTDOWN_DEADLINE_S`` ends the process with code 1 (see above).
    """
    stop = []
    for sig in STOP_SIGNALS:
        signal.signal(sig, lambda *_: stop.append(True))
    try:
        rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    except _rclpy.RCLError as exc:       # e.g. a -p value that is not YAML
        hint = ARGUMENT_HINT if 'parameter override' in str(exc) else ''
        print(f'[ERROR] cannot start: {exc}'.split(', at /')[0] + hint, file=sys.stderr)
        return 2
    node = executor = None
    try:
        node = make_node()
        executor = _executor(node)
        executor.add_node(node)
        never = Future()
        while not stop and rclpy.ok(context=node.context) and not (done and done(node)):
            executor.spin_until_future_complete(never, timeout_sec=SPIN_SLICE_S)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except StartupError as exc:
        print(f'[ERROR] {exc}', file=sys.stderr)
        return 2
    finally:
        _teardown(node, executor)
    return 0


def _teardown(node, executor):
    """Shut the executor down, destroy the node and the context, under the shutdown deadline."""
    faulthandler.dump_traceback_later(SHUTDOWN_DEADLINE_S, exit=True, file=sys.__stderr__)
    try:
        if executor is not None:
            executor.shutdown()
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    finally:
        faulthandler.cancel_dump_traceback_later()


def parameter_argument(name, argv=None):
    """The value of parameter ``name`` among the command-line ROS arguments, or '': ``-p name:=value``
    (or ``--param``) if given, else ``name`` in the node sections of the ``--params-file`` files
    (launch_ros passes ``Node(parameters=[{...}])`` that way) that apply to this node: with a
    ``-r __node:=NAME`` remap (launch_ros' ``name=``), the sections whose node pattern matches its
    fully qualified name (``/**``, ``NAME``, ``/ns/NAME``, wildcards), else every section. Raises
    StartupError if those sections disagree.

    For a parameter needed before the node exists (``leg`` names the CPG node). A short-lived probe
    node would do, but creating and destroying one at start-up sometimes hangs inside rclpy.
    """
    args = sys.argv if argv is None else argv
    value, files, remaps = '', [], {}
    for flag, item in zip(args, args[1:]):
        if flag in ('-p', '--param') and item.startswith(f'{name}:='):
            value = item[len(name) + 2:]
        elif flag == '--params-file':
            files.append(item)
        elif flag in ('-r', '--remap'):
            key, _, target = item.rpartition(':=')
            remaps[key.rpartition(':')[2]] = target       # ``node:__node:=x`` applies to node, taken as is
    if value:
        return value
    node = remaps.get('__node')
    fqn = None if node is None else f'{remaps.get("__ns", "/").rstrip("/")}/{node}'
    found = {str(v) for path in files for v in _file_values(path, name, fqn)}
    if len(found) > 1:
        raise StartupError(f'parameter {name}: the parameters files give {", ".join(sorted(found))}'
                           f'{"" if fqn is None else f" for {fqn}"}; choose one with -p {name}:=...')
    return found.pop() if found else ''


def _applies(keys, fqn):
    """Whether a ``ros__parameters`` block under the section ``keys`` (outermost first) is for the
    node ``fqn`` (None: any node), as rcl matches them: each key is a name or a namespace path, a
    ``*`` token stands for one name and ``**`` for any number."""
    if fqn is None:
        return True
    tokens = [t for key in keys for t in str(key).split('/') if t]
    pattern = ''.join('(/[^/]+)*' if t == '**' else '/[^/]+' if t == '*' else '/' + re.escape(t) for t in tokens)
    return re.fullmatch(pattern, fqn) is not None


def _file_values(path, name, fqn=None):
    """Values of ``name`` in the ``ros__parameters`` blocks of a parameters file that apply to
    ``fqn`` (any nesting of namespace and node sections); none if the file cannot be read (rclpy
    reports that itself)."""
    try:
        with open(path) as f:
            doc = yaml.safe_load(f)
    except (OSError, yaml.YAMLError):
        return []
    values, sections = [], [((), doc)]
    while sections:
        keys, section = sections.pop()
        if not isinstance(section, dict):
            continue
        params = section.get('ros__parameters')
        if isinstance(params, dict) and name in params and _applies(keys, fqn):
            values.append(params[name])
        sections.extend((keys + (k,), v) for k, v in section.items() if k != 'ros__parameters')
    return values
