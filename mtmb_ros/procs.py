"""Child processes that never outlive their parent.

A benchmark's pool worker or a launched node left running after its parent is killed goes on working: an
orphaned benchmark worker went on appending to an experiment log while the restarted benchmark resumed the
same folder. Linux's ``PR_SET_PDEATHSIG`` has the kernel send the child SIGTERM when its parent dies, even
by SIGKILL.
"""

import ctypes
import signal

PR_SET_PDEATHSIG = 1


def die_with_parent() -> None:
    """Ask the kernel to SIGTERM this process when its parent dies.

    A Popen ``preexec_fn`` (in the child, between fork and exec) or a multiprocessing pool's ``initializer``.
    Without the call (another OS, no libc) the process just lives on as before.
    """
    try:
        ctypes.CDLL('libc.so.6', use_errno=True).prctl(PR_SET_PDEATHSIG, signal.SIGTERM)
    except (OSError, AttributeError):
        pass
