"""Run a service module as a child that dies with its parent (``python -m nad.tools.launch.child MODULE ARGS``).

``nad run`` starts every service through this, so a parent killed with SIGKILL (or a closed
terminal) leaves no stray services behind: on Linux the kernel sends the child SIGTERM when its
parent goes (PR_SET_PDEATHSIG), and the service then shuts down as on any SIGTERM. Once the
service's main has returned, the process ends at once (:func:`exit_now`).
"""

from __future__ import annotations

import ctypes
import logging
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
    try:
        runpy.run_module(module, run_name="__main__", alter_sys=True)
        code = 0
    except SystemExit as done:
        code = done.code if isinstance(done.code, int) else (0 if done.code is None else 1)
        if done.code is not None and not isinstance(done.code, int):
            print(done.code, file=sys.stderr)
    exit_now(code)


def exit_now(code: int) -> None:
    """End the process once the service's main returned (everything closed, files written):
    without the interpreter's teardown of its modules and Zenoh's threads, which takes 0.3-0.5 s
    on two loaded cores for a process holding numpy, OpenCV and Zenoh, at each stop stage of a run."""
    logging.shutdown()
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(code)


if __name__ == "__main__":
    main()
