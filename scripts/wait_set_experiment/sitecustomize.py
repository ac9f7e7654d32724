"""Experiment, not part of the package: the lean node parts spun by a hand-made wait set.

    LIEPC_LEAN_EXECUTOR=single PYTHONPATH=scripts/wait_set_experiment \
        python scripts/bench_floors.py 120 bringup

(``single``: it replaces the SingleThreadedExecutor's loop and stops on the part's guard
condition; the EventsExecutor's parts have none.)

Every process started with this folder on ``PYTHONPATH`` imports it first (Python's
``sitecustomize``); it patches :class:`liepc_guidance.ros.runtime._Spinner` so that a
:class:`~liepc_guidance.ros.runtime.LeanNode` part without timers (the guidance node's
control path, a lockstep ``sim_node_io``, the ping-pong floor) is spun by one rcl wait set
of its subscriptions and guard conditions, waited on, the ready samples taken and handed
to their callbacks, instead of rclpy's SingleThreadedExecutor (which rebuilds its wait set
and runs a task per callback). Every other part keeps the executor. It measures what the
executor costs per step (docs/BENCHMARKS.md, issue 17); the lean parts now use rclpy's
EventsExecutor instead (docs/NODES.md "Threads and shutdown").
"""

from __future__ import annotations

import importlib.abc
import importlib.util
import sys


def _wait_set_run(runtime, original):
    """A replacement of ``_Spinner.run`` for lean parts without timers."""
    from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
    from rclpy.subscription import Subscription

    def run(self) -> None:
        node = next(iter(self.executor.get_nodes()))
        if not isinstance(node, runtime.LeanNode) or list(node.timers):
            original(self)
            return
        subs, guards = list(node.subscriptions), list(node.guards)
        info = [s._callback_type is Subscription.CallbackType.WithMessageInfo for s in subs]
        wait_set = _rclpy.WaitSet(len(subs), len(guards), 0, 0, 0, 0, node.context.handle)
        try:
            while not self._stopping and node.context.ok():
                wait_set.clear_entities()
                for s in subs:
                    wait_set.add_subscription(s.handle)
                for g in guards:
                    wait_set.add_guard_condition(g.handle)
                wait_set.wait(-1)
                ready = wait_set.get_ready_entities("subscription")
                for s, with_info in zip(subs, info, strict=True):
                    taken = s.handle.take_message(s.msg_type, s.raw) \
                        if s.handle.pointer in ready else None
                    if taken is not None:
                        s.callback(*taken) if with_info else s.callback(taken[0])
        except BaseException as exc:  # noqa: BLE001 - as _Spinner.run: re-raised by run_node
            self.error = exc
        finally:
            self.done.set()

    return run


class _Patch(importlib.abc.MetaPathFinder):
    """Patches ``liepc_guidance.ros.runtime`` right after it is imported."""

    def find_spec(self, fullname, path, target=None):
        if fullname != "liepc_guidance.ros.runtime":
            return None
        sys.meta_path.remove(self)
        spec = importlib.util.find_spec(fullname)
        load = spec.loader.exec_module

        def exec_module(module) -> None:
            load(module)
            module._Spinner.run = _wait_set_run(module, module._Spinner.run)

        spec.loader.exec_module = exec_module
        return spec


sys.meta_path.insert(0, _Patch())
