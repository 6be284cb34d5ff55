"""Whether PyBullet can open its window here (no pybullet import: the runner's CLI checks its
input before any heavy import)."""
import os
import sys


def display_problem(config):
    """Why ``config.gui`` cannot open PyBullet's window here, or ''. Without an X display PyBullet
    ends the whole process with "cannot connect to X server" instead of raising."""
    if config.gui and sys.platform.startswith('linux') and not os.environ.get('DISPLAY'):
        return 'gui: the PyBullet window needs an X display and DISPLAY is not set (gui false runs headless)'
    return ''
