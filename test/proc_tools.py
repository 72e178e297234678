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
