"""The Jazzy entry-point pattern shared by every executable."""
import sys

import rclpy
from rclpy.executors import ExternalShutdownException

from .params import StartupError


def run(make_node, args=None, spin=rclpy.spin):
    """``rclpy.init``, build the node, ``spin`` it until Ctrl-C / SIGTERM / shutdown, clean up.

    Returns the process exit code: 0 on a normal or signalled stop, 2 when the node refused its
    parameters (the reason is printed).
    """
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
