"""bench/soak.py: what it samples of a process and its children (the run itself is the bench)."""

import os
import subprocess
import sys
import time

from bench_scripts import load


def _bench():
    return load('soak')


def test_memory_descriptors_and_threads_count_the_children_too():
    b = _bench()
    alone = b.fds_threads(os.getpid())
    child = subprocess.Popen([sys.executable, '-c', 'import time; time.sleep(30)'], stdin=subprocess.PIPE)
    try:
        time.sleep(0.5)
        with_child = b.fds_threads(os.getpid())
        assert with_child[1] >= alone[1] + 1 and with_child[0] > alone[0]
        assert b.rss_kb(os.getpid()) > b.rss_kb(child.pid) > 0
    finally:
        child.kill()
        child.wait()
    assert b.fds_threads(child.pid) == (0, 0) and b.rss_kb(child.pid) == 0
