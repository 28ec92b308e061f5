"""Run rclpy nodes until SIGINT/SIGTERM with the EventsExecutor.

The EventsExecutor's ``spin()`` in this rclpy does not return when rclpy's own signal handlers fire
(measured: the process ignored SIGINT and SIGTERM), so rclpy is initialised without signal handlers,
ours set a flag, and the executor spins in ``spin_once`` slices that check it.
"""

from __future__ import annotations

import signal
import threading
from collections.abc import Callable, Sequence

import rclpy
from rclpy.executors import Executor
from rclpy.experimental import EventsExecutor
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions

SPIN_SLICE = 0.1  # [s] longest wait between two checks of the stop flag


def init(args: Sequence[str] | None = None) -> threading.Event:
    """rclpy.init without rclpy's signal handlers; returns the event set by SIGINT/SIGTERM."""
    rclpy.init(args=list(args) if args is not None else None, signal_handler_options=SignalHandlerOptions.NO)
    stop = threading.Event()

    def handler(signum: int, frame: object) -> None:
        stop.set()

    signal.signal(signal.SIGINT, handler)
    signal.signal(signal.SIGTERM, handler)
    return stop


def spin_until_stopped(
    nodes: Sequence[Node],
    stop: threading.Event,
    on_stop: Callable[[], None] | None = None,
    executor: Executor | None = None,
) -> None:
    """Spin ``nodes`` until ``stop`` is set, then call ``on_stop``, destroy the nodes and shut rclpy down.

    ``executor``: default an EventsExecutor.
    """
    executor = executor if executor is not None else EventsExecutor()
    for node in nodes:
        executor.add_node(node)
    try:
        while not stop.is_set() and rclpy.ok():
            executor.spin_once(timeout_sec=SPIN_SLICE)
    finally:
        if on_stop is not None:
            on_stop()
        executor.shutdown()
        for node in nodes:
            node.destroy_node()
        if rclpy.ok():
            rclpy.shutdown()
