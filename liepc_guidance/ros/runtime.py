"""The spin loop every node of this package runs: rclpy init, signals, clean shutdown."""

from __future__ import annotations

import signal
import sys

import rclpy
from rclpy.exceptions import ParameterException
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.signals import SignalHandlerOptions

from liepc_guidance.ros.environment import ensure_localhost_discovery


def run_node(factory, name: str, args: list[str] | None = None) -> int:
    """Initialise rclpy, build the node with ``factory()`` and spin until SIGINT/SIGTERM.

    Returns the exit code: 0 after a signal, 2 if the node could not be built (bad
    parameters; the reason is printed, no traceback). rclpy's own signal handlers are
    replaced by ones that only set a flag, so that a signal never invalidates the context
    in the middle of a callback; the spin loop then stops and everything is destroyed in
    order.
    """
    ensure_localhost_discovery()
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    stop = []
    previous = {sig: signal.signal(sig, lambda *_: stop.append(True))
                for sig in (signal.SIGINT, signal.SIGTERM)}
    try:
        try:
            node = factory()
        except (ValueError, ImportError, ParameterException) as exc:
            print(f"{name}: invalid parameters: {exc}", file=sys.stderr)
            return 2
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        try:
            while not stop:
                executor.spin_once(timeout_sec=0.1)
        except (KeyboardInterrupt, ExternalShutdownException):
            pass
        finally:
            executor.shutdown()
            node.destroy_node()
        return 0
    finally:
        rclpy.try_shutdown()
        for sig, handler in previous.items():
            signal.signal(sig, handler)
