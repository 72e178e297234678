"""The test helpers' own guarantees: a process the tests start does not outlive a killed pytest."""

import os
import signal
import subprocess
import sys
import time

from ros_session import alive, HERE

PARENT = (
    'import sys, time\n'
    f'sys.path.insert(0, {HERE!r})\n'
    'from ros_session import popen\n'
    "child = popen([sys.executable, '-c', 'import time; time.sleep(120)'])\n"
    'print(child.pid, flush=True)\n'
    'time.sleep(120)\n'
)


def test_a_child_dies_with_its_killed_parent():
    parent = subprocess.Popen([sys.executable, '-c', PARENT], stdout=subprocess.PIPE, text=True)
    try:
        child = int(parent.stdout.readline())
        assert alive(child)
        parent.send_signal(signal.SIGKILL)       # as when CI's timeout kills pytest: no clean-up runs
        parent.wait(timeout=10)
        end = time.monotonic() + 10
        while alive(child) and time.monotonic() < end:
            time.sleep(0.05)
        assert not alive(child), 'the child outlived its killed parent'
    finally:
        if parent.poll() is None:
            parent.kill()
        try:
            os.kill(child, signal.SIGKILL)
        except (OSError, NameError):
            pass
