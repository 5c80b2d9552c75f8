"""Run a service module as a child that dies with its parent (``python -m nad.tools.launch.child MODULE ARGS``).

``nad run`` starts every service through this, so a parent killed with SIGKILL (or a closed
terminal) leaves no stray services behind: on Linux the kernel sends the child SIGTERM when its
parent goes (PR_SET_PDEATHSIG), and the service then shuts down as on any SIGTERM.
"""

from __future__ import annotations

import ctypes
import os
import runpy
import signal
import sys

PR_SET_PDEATHSIG = 1


def die_with_parent() -> None:
    if not sys.platform.startswith("linux"):
        return
    parent = os.getppid()
    try:
        ctypes.CDLL(None, use_errno=True).prctl(PR_SET_PDEATHSIG, signal.SIGTERM)
    except (OSError, AttributeError):
        return
    if os.getppid() != parent:  # the parent died before the request took effect
        os.kill(os.getpid(), signal.SIGTERM)


def main() -> None:
    if len(sys.argv) < 2:
        sys.exit("usage: python -m nad.tools.launch.child MODULE [ARGS...]")
    die_with_parent()
    module = sys.argv[1]
    sys.argv = [module, *sys.argv[2:]]
    runpy.run_module(module, run_name="__main__", alter_sys=True)


if __name__ == "__main__":
    main()
