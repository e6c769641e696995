"""Ending a process without the interpreter's teardown (pg_sim_ros.apps.process_exit): what a normal exit does
before the finalisation still happens (atexit handlers, flushed streams, the exit status), the finalisation itself
does not; and the normal exit is kept where it still has work (a live thread, rclpy)."""

from __future__ import annotations

import subprocess
import sys
import textwrap

import pytest

#: A child that leaves a trace of each part of its exit: "atexit" from a handler, "teardown" from an object freed
#: only by the interpreter's finalisation, and unflushed text on stdout.
CHILD = textwrap.dedent("""
    import atexit, sys, threading, time, types
    from pg_sim_ros.apps.process_exit import exit_now, exit_now_at_exit

    class FreedAtTeardown:
        def __del__(self):
            sys.stderr.write("teardown\\n")

    marker = FreedAtTeardown()
    atexit.register(lambda: sys.stderr.write("atexit\\n"))
    sys.stdout.write("unflushed")
    how = sys.argv[1]
    if how == "thread":
        threading.Thread(target=lambda: (time.sleep(0.3), sys.stdout.write(" thread done"))).start()
    if how == "rclpy":
        sys.modules["rclpy"] = types.ModuleType("rclpy")
    if how == "at_exit":
        exit_now_at_exit()
        sys.exit(0)
    if how == "normal":
        sys.exit(3)
    exit_now(3)
""")


def _child(how: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-c", CHILD, how], capture_output=True, text=True, timeout=60, check=False)


def test_a_normal_exit_leaves_the_teardown_trace() -> None:
    """The control: the trace the other tests look for is there when the interpreter tears down."""
    result = _child("normal")
    assert (result.returncode, result.stdout) == (3, "unflushed")
    assert result.stderr.split() == ["atexit", "teardown"], result.stderr


def test_exit_now_runs_atexit_flushes_and_skips_the_teardown() -> None:
    result = _child("now")
    assert (result.returncode, result.stdout) == (3, "unflushed")
    assert result.stderr.split() == ["atexit"], result.stderr


def test_exit_now_at_exit_ends_the_interpreter_exit_early() -> None:
    result = _child("at_exit")
    assert (result.returncode, result.stdout) == (0, "unflushed")
    assert result.stderr.split() == ["atexit"], result.stderr


@pytest.mark.parametrize("how", ["thread", "rclpy"])
def test_exit_now_keeps_the_normal_exit_while_it_has_work(how: str) -> None:
    """A live non-daemon thread is waited for and rclpy's clean-up is left to it: sys.exit, teardown included."""
    result = _child(how)
    assert result.returncode == 3
    assert result.stdout == ("unflushed thread done" if how == "thread" else "unflushed")
    assert result.stderr.split() == ["atexit", "teardown"], result.stderr
