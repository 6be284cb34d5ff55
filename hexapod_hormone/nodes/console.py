"""The executables' entry points. Importing a node's module (numpy, rclpy, PyBullet) takes about
half a second; a Ctrl-C, SIGTERM or SIGHUP in that time ends the process at once with exit code 0,
as one after the node has started does (entry.run), instead of with a KeyboardInterrupt traceback.
Until entry.run takes the signals over there is no node, file or DDS participant to clean up."""
import importlib
import os
import signal


def _stop(signum, frame):
    os._exit(0)


def _main_of(module):
    def main():
        for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):   # entry.STOP_SIGNALS, without its imports
            signal.signal(sig, _stop)
        return importlib.import_module(f'{__package__}.{module}').main()
    main.__name__ = module
    return main


sim_node = _main_of('sim_node')
cpg_node = _main_of('cpg_node')
hormone_node = _main_of('hormone_node')
damage_injector = _main_of('damage_injector')
recorder = _main_of('recorder')
