"""Ending a ``pgsim`` process without the interpreter's final teardown.

Once numba's compiled kernels are loaded, CPython's finalisation frees every module, object and LLVM code object
one by one. That takes about 0.25 s (measured 2026-12-17, 2 cores): an eighth of the whole process of a 4-s ``pgsim
simulate`` run, and half a second at the end of a sweep, whose pool waits for each worker process to exit. A process
with nothing left to do but free its memory can skip it.

:func:`exit_now` runs what a normal exit runs before the finalisation:

- the ``atexit`` handlers, among them ``logging.shutdown`` and the pending ``weakref.finalize`` callbacks (such as
  the removal of temporary directories);
- the flushing of the standard streams.

It then ends the process with :func:`os._exit`. Files opened with ``with`` are closed by then. It leaves the exit
to ``sys.exit`` when a normal exit would still wait for something or leave it to a library:

- a live non-daemon thread;
- the ROS client library loaded (rclpy shuts its context and DDS entities down itself).

References
----------
Python documentation, ``os._exit`` and ``atexit``, https://docs.python.org/3/library/os.html#os._exit
"""

from __future__ import annotations

import atexit
import os
import sys
import threading
from typing import NoReturn

__all__ = ["exit_now", "exit_now_at_exit"]


def exit_now(code: int) -> NoReturn:
    """End the process with exit status ``code`` (module docstring): the ``atexit`` handlers, the standard streams
    flushed, then :func:`os._exit`; :func:`sys.exit` instead while a non-daemon thread lives or rclpy is loaded."""
    if _needs_normal_exit():
        sys.exit(code)
    atexit._run_exitfuncs()  # CPython's own call at exit (a private name, there since Python 3.0)
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError):  # a closed stream or a broken pipe: a normal exit would lose the text too
            pass
    os._exit(code)


def exit_now_at_exit() -> None:
    """End this process by :func:`exit_now` with status 0 when its interpreter exits.

    For the sweep's local worker processes: their pool reads each case's result from a pipe, not the worker's exit
    status, and waits for each worker to exit."""

    def handler() -> None:
        atexit.unregister(handler)   # exit_now runs the handlers that are left
        exit_now(0)

    atexit.register(handler)


def _needs_normal_exit() -> bool:
    """Whether a normal exit still has work: a live non-daemon thread besides this one, or rclpy loaded."""
    current = threading.current_thread()
    return "rclpy" in sys.modules or any(thread.is_alive() and not thread.daemon and thread is not current
                                         for thread in threading.enumerate())
