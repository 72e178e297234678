"""Looking at processes from a test: is one alive, which are another's children (Linux /proc)."""

import os


def stat(pid):
    """Return the fields of /proc/<pid>/stat after the command name (state, ppid, ...), or None if gone."""
    try:
        with open(f'/proc/{pid}/stat') as f:
            return f.read().rsplit(')', 1)[1].split()
    except (FileNotFoundError, ProcessLookupError):
        return None


def alive(pid):
    """Whether process ``pid`` runs (a zombie does not)."""
    s = stat(pid)
    return s is not None and s[0] != 'Z'


def children(pid):
    """Return the live children of process ``pid``."""
    out = []
    for d in os.listdir('/proc'):
        if d.isdigit():
            s = stat(d)
            if s is not None and int(s[1]) == pid and s[0] != 'Z':
                out.append(int(d))
    return out


def assert_workers_die_with(run, logs, count=2, timeout=120.0):
    """SIGKILL ``run`` once ``count`` logs (glob ``logs``) are written; assert its children die and stop writing.

    An orphaned pool worker would go on appending to its experiment's log beside a resumed run's. The
    workers found at the kill are killed in the end whatever the outcome.
    """
    import glob
    import signal
    import time

    def started():
        found = glob.glob(logs)
        return len(found) == count and all(os.path.getsize(p) for p in found)
    workers = []
    try:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline and not started():
            time.sleep(0.05)
        workers = [w for w in children(run.pid) if alive(w)]
        assert started() and run.poll() is None          # every worker is in its experiment
        run.send_signal(signal.SIGKILL)
        run.wait(10)
        deadline = time.monotonic() + 5
        while any(alive(w) for w in workers) and time.monotonic() < deadline:
            time.sleep(0.05)
        assert workers and not any(alive(w) for w in workers)
        sizes = [os.path.getsize(p) for p in glob.glob(logs)]
        time.sleep(0.5)
        assert [os.path.getsize(p) for p in glob.glob(logs)] == sizes      # nobody writes the logs any more
    finally:
        for pid in [run.pid] + workers:
            if alive(pid):
                os.kill(pid, signal.SIGKILL)
