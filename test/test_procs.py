"""Children that die with their parent, even when the parent is SIGKILLed."""

import os
import signal
import subprocess
import sys
import time

from proc_tools import alive

PARENT = '''
import subprocess, sys, time
from mtmb_ros.procs import die_with_parent
child = subprocess.Popen([sys.executable, '-c', 'import time; time.sleep(60)'], preexec_fn=die_with_parent)
print(child.pid, flush=True)
time.sleep(60)
'''


def test_a_child_dies_when_its_parent_is_killed():
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    parent = subprocess.Popen([sys.executable, '-c', PARENT], stdout=subprocess.PIPE, text=True, cwd=root,
                              env={**os.environ, 'PYTHONPATH': root})
    try:
        child = int(parent.stdout.readline())
        assert alive(child)
    finally:
        parent.send_signal(signal.SIGKILL)
        parent.wait(10)
    deadline = time.monotonic() + 10
    while alive(child) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert not alive(child)
