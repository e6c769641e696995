"""What the nodes share: the spin-until-signal entry point and the 2-D ``Float64MultiArray`` layout."""

from __future__ import annotations

import signal
import sys
from collections.abc import Callable, Sequence
from typing import Any

import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from std_msgs.msg import MultiArrayDimension, MultiArrayLayout

from ..errors import PgSimError

__all__ = ["array_layout", "run_node"]


def array_layout(rows: int, labels: tuple[str, str], cols: int) -> MultiArrayLayout:
    """Row-major layout ``[(labels[0], rows), (labels[1], cols)]`` with no data offset."""
    return MultiArrayLayout(dim=[MultiArrayDimension(label=labels[0], size=rows, stride=rows * cols),
                                 MultiArrayDimension(label=labels[1], size=cols, stride=cols)], data_offset=0)


def run_node(factory: Callable[[], Node], name: str, args: Sequence[str] | None = None, *,
             until: Callable[[Node], Any] | None = None) -> int:
    """Build the node and spin it until SIGINT or SIGTERM (exit code 0); 2 with one line on invalid input.

    With ``until``, spinning also ends when the future ``until(node)`` completes (a replay reaching the end of
    its bag). The executor exists before the node, so a signal during start-up never meets a half-built one;
    the shutdown follows ros2/demos (catch ``KeyboardInterrupt`` and ``ExternalShutdownException``, then
    ``destroy_node`` and ``try_shutdown``). SIGINT and SIGTERM shut the context down through rclpy's signal
    handlers, which ends the spin between two callbacks: Python's own SIGINT handler is replaced by one that does
    nothing, because its ``KeyboardInterrupt`` would be raised inside a callback (e.g. between a bag write and its
    count, leaving the stream description one message short). A publish or the next wait set after the shutdown can
    raise an ``RCLError``; once the context is down that counts as the shutdown.
    """
    previous = signal.signal(signal.SIGINT, _leave_it_to_rclpy)
    rclpy.init(args=args)
    node = None
    code = 0
    try:
        executor = SingleThreadedExecutor()
        node = factory()
        executor.add_node(node)
        if until is None:
            executor.spin()
        else:
            executor.spin_until_future_complete(until(node))
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except PgSimError as exc:
        print(f"{name}: error: {exc}", file=sys.stderr)
        code = 2
    except Exception:  # a signal during a publish or wait can surface as an RCLError: still a shutdown
        if rclpy.ok():
            raise
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
        signal.signal(signal.SIGINT, previous)
    return code


def _leave_it_to_rclpy(signum: int, frame: Any) -> None:
    """Python-level SIGINT handler of a spinning node: nothing to do, rclpy's handler shuts the context down."""
