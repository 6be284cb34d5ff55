"""Whether PyBullet can open its window here (no pybullet import: the runner's CLI checks its
input before any heavy import). ``python -m hexapod_hormone.sim.display`` prints the reason and
exits 2 when it cannot (scripts/launch.sh asks before it creates a run folder)."""
import ctypes
import ctypes.util
import os
import sys


def _x_server_problem(display):
    """Why the X server of ``display`` refuses a connection, or '' if it accepts one or libX11 is not
    here to ask (then PyBullet is left to try)."""
    library = ctypes.util.find_library('X11')
    if library is None:
        return ''
    try:
        xlib = ctypes.CDLL(library)
    except OSError:
        return ''
    xlib.XOpenDisplay.restype = ctypes.c_void_p
    xlib.XOpenDisplay.argtypes = [ctypes.c_char_p]
    xlib.XCloseDisplay.argtypes = [ctypes.c_void_p]
    handle = xlib.XOpenDisplay(display.encode())
    if not handle:
        return f'gui: cannot connect to the X display DISPLAY={display} (gui false runs headless)'
    xlib.XCloseDisplay(handle)
    return ''


def window_problem():
    """Why PyBullet's window cannot open here, or ''. Without an X display PyBullet ends the whole
    process with "cannot connect to X server" instead of raising."""
    if not sys.platform.startswith('linux'):
        return ''
    display = os.environ.get('DISPLAY')
    if not display:
        return 'gui: the PyBullet window needs an X display and DISPLAY is not set (gui false runs headless)'
    return _x_server_problem(display)


def display_problem(config):
    """:func:`window_problem` if ``config.gui``, else ''."""
    return window_problem() if config.gui else ''


def main():
    problem = window_problem()
    if problem:
        print(f'[ERROR] {problem}', file=sys.stderr)
    return 2 if problem else 0


if __name__ == '__main__':
    raise SystemExit(main())
