"""The Jazzy entry-point pattern shared by every executable."""
import os
import sys

import rclpy
from rclpy.executors import ExternalShutdownException

from .params import StartupError


def spin_events(node):
    """Spin on the C++ events executor: far less per-callback overhead than rclpy's Python one.

    A ``spin_once`` loop, because this rclpy's ``EventsExecutor.spin()`` never fires timers.
    """
    from rclpy.experimental import EventsExecutor
    executor = EventsExecutor(context=node.context)
    executor.add_node(node)
    try:
        while rclpy.ok(context=node.context):
            executor.spin_once(timeout_sec=0.1)
    finally:
        executor.shutdown()


def run(make_node, args=None, spin=None):
    """``rclpy.init``, build the node, ``spin`` it until Ctrl-C / SIGTERM / shutdown, clean up.

    Returns the process exit code: 0 on a normal or signalled stop, 2 when the node refused its
    parameters (the reason is printed).
    """
    if spin is None:
        spin = rclpy.spin if os.environ.get('HEXAPOD_EXECUTOR') == 'single' else spin_events
    rclpy.init(args=args)
    node = None
    try:
        node = make_node()
        spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except StartupError as exc:
        print(f'[ERROR] {exc}', file=sys.stderr)
        return 2
    except Exception:
        if rclpy.ok():
            raise
        # a signal shut the context down while a callback was publishing: a normal stop
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return 0


def read_string_parameter(name, description):
    """Read a ``-p name:=value`` override before the real node exists (e.g. ``leg``, which names it)."""
    from rclpy.node import Node
    from rcl_interfaces.msg import ParameterDescriptor
    probe = Node('_hexapod_param_probe', start_parameter_services=False)
    try:
        return probe.declare_parameter(name, '', ParameterDescriptor(description=description)).value
    finally:
        probe.destroy_node()
