"""A child process that ends with its parent, SIGKILL of the parent included (Linux).

``prctl(PR_SET_PDEATHSIG)`` asks the kernel for a signal when the parent dies; it cannot help a
child whose parent died *before* the call (a node still importing, an analysis worker still
starting): the child then compares its parent with the one it was started by, and ends itself.
No ROS here: used by the node launcher (:func:`blade_sim.ros.interfaces.run_node`), the
analyzer's worker process and the campaign runner's node processes.
"""

from __future__ import annotations

import os
import signal

__all__ = ["PARENT_ENV", "exit_with_parent"]

#: Environment variable a parent sets to its pid for a child that must end with it (the
#: campaign runner for its node processes); "1" means "whichever parent I have now".
PARENT_ENV = "BLADE_TUNNEL_EXIT_WITH_PARENT"


def exit_with_parent(parent: int | None = None, sig: int = signal.SIGTERM) -> bool:
    """Get ``sig`` when the parent dies; if ``parent`` (the pid the parent had when it started
    this process; default: the current parent) is already gone, get it now. Returns False where
    the kernel has no such call (not Linux)."""
    import ctypes

    expected = os.getppid() if parent is None else parent
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(1, int(sig), 0, 0, 0)          # PR_SET_PDEATHSIG
    except (OSError, AttributeError):
        return False
    if os.getppid() != expected:                  # the parent died before the call
        os.kill(os.getpid(), sig)
    return True
