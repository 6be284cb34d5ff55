"""The executables' entry pattern (nodes/entry.py): exit codes and the shutdown deadline."""
import subprocess
import sys
import time

import pytest

from graph_harness import ROOT, new_domain, ros_env

# A node whose teardown takes ``hang`` s, run through entry.run with a 0.5 s deadline; after run()
# returns the script stays alive 1 s more, so a watchdog left armed would still fire.
SCRIPT = '''
import sys, time
from rclpy.node import Node
from hexapod_hormone.nodes import entry

class Slow(Node):
    def destroy_node(self):
        time.sleep({hang})
        return super().destroy_node()

entry.SHUTDOWN_DEADLINE_S = 0.5
code = entry.run(lambda: Slow('slow_teardown'), done=lambda node: True)
time.sleep(1.0)
sys.exit(code)
'''


@pytest.mark.parametrize('hang,code,watchdog', [(0.0, 0, False), (30.0, 1, True)])
def test_a_teardown_past_the_deadline_ends_the_process_and_says_where(hang, code, watchdog):
    start = time.monotonic()
    done = subprocess.run([sys.executable, '-c', SCRIPT.format(hang=hang)], cwd=ROOT, env=ros_env(new_domain()),
                          capture_output=True, text=True, timeout=20)
    assert done.returncode == code, done.stderr
    assert time.monotonic() - start < 10
    assert ('Timeout (0:00:00.500000)!' in done.stderr) is watchdog
    assert ('in destroy_node' in done.stderr) is watchdog
