"""The spin loop every node of this package runs: rclpy init, signals, clean shutdown.

A node process may consist of several rclpy nodes (``parts``): the guidance node and the
plant keep their control path in a lean node of its own (:class:`LeanNode`: one
subscription, its publishers, no parameter services, no rosout, no /clock), so that the
wait set rclpy's executor rebuilds on every message holds ~3 entities instead of ~20.
Each part is spun by an executor of its own in its own thread; waiting releases the GIL,
so the part that is not busy costs the other nothing. The main thread only waits for
SIGINT/SIGTERM (or a spin thread that failed), then stops the executors and destroys the
nodes in order.

Which executor: a node proper (parameter services, guard conditions, waitables) gets a
:class:`~rclpy.executors.SingleThreadedExecutor`. A :class:`LeanNode` (subscriptions,
publishers and timers only, no guard condition) gets rclpy's own
:func:`rclpy.experimental.EventsExecutor` (C++: no wait set rebuilt per message, no task
per callback) unless ``LIEPC_LEAN_EXECUTOR=single`` selects the SingleThreadedExecutor
for it too (issue 17; docs/NODES.md "Threads and shutdown").
"""

from __future__ import annotations

import gc
import os
import signal
import sys
import threading
from collections.abc import Callable
from enum import Enum

import rclpy
from rclpy.event_handler import PublisherEventCallbacks, SubscriptionEventCallbacks
from rclpy.exceptions import ParameterException
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.experimental import EventsExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.signals import SignalHandlerOptions
from rclpy.subscription import Subscription
from rclpy.task import Future

from liepc_guidance.processes import cpu_affinity, pin_process
from liepc_guidance.ros.environment import ensure_localhost_discovery

NO_PUBLISHER_EVENTS = {"event_callbacks": PublisherEventCallbacks(use_default_callbacks=False)}
"""``create_publisher`` options: no default QoS-event handlers (two wait-set entries each)."""
NO_SUBSCRIPTION_EVENTS = {
    "event_callbacks": SubscriptionEventCallbacks(use_default_callbacks=False)}
"""``create_subscription`` options: no default QoS-event handlers."""
JOIN_TIMEOUT = 5.0
"""Seconds to wait for a spin thread to return after it was told to stop."""
LEAN_EXECUTOR_ENV = "LIEPC_LEAN_EXECUTOR"
"""Environment variable choosing the executor of the lean parts: ``events`` or ``single``."""


class LeanExecutor(Enum):
    """The executor that spins the lean parts (the value: its :data:`LEAN_EXECUTOR_ENV`)."""

    EVENTS = "events"   # rclpy.experimental.EventsExecutor: the default, measured faster
    SINGLE = "single"   # rclpy's SingleThreadedExecutor


LEAN_EXECUTORS = tuple(LeanExecutor)
"""The choices of :data:`LEAN_EXECUTOR_ENV`, the default first (measured faster, issue 17)."""
EVENTS_SPIN_PERIOD = 0.5
"""Seconds per EventsExecutor spin call. rclpy 7.1.6's ``spin()`` and
``spin_until_future_complete(f)`` without a timeout busy-wait holding the GIL (measured:
the process's other threads stall and ``shutdown`` never returns); with a timeout they
block properly, so the spin loop calls it with one (a call per period, not per message)."""


def lean_executor() -> LeanExecutor:
    """The executor kind of the lean parts, from :data:`LEAN_EXECUTOR_ENV` (default events).

    Raises ValueError naming the variable and the choices for any other value.
    """
    kind = os.environ.get(LEAN_EXECUTOR_ENV, "").strip().lower()
    if not kind:
        return LEAN_EXECUTORS[0]
    try:
        return LeanExecutor(kind)
    except ValueError:
        raise ValueError(f"{LEAN_EXECUTOR_ENV}={kind!r}: expected one of "
                         f"{', '.join(e.value for e in LEAN_EXECUTORS)}") from None


class LeanNode(Node):
    """A node whose wait set holds only what its owner creates.

    No parameter services, no type-description service, no rosout publisher, no /clock
    subscription (``use_sim_time`` is forced off: a part that needs the simulated time reads
    its owner's clock) and no QoS-event handlers on the /parameter_events publisher rclpy
    creates itself. Create its publishers and subscriptions with
    :data:`NO_PUBLISHER_EVENTS` / :data:`NO_SUBSCRIPTION_EVENTS`, a subscription whose
    callback takes the message info with :meth:`create_info_subscription`.

    ``spin_kind``: the executor :func:`run_node` spins it with, :func:`lean_executor` at
    construction.
    """

    def __init__(self, name: str, **kwargs) -> None:
        self.spin_kind = lean_executor()
        super().__init__(name, start_parameter_services=False, enable_rosout=False,
                         parameter_overrides=[
                             Parameter("use_sim_time", value=False),
                             Parameter("start_type_description_service", value=False)],
                         **kwargs)
        events = self._parameter_event_publisher
        for handler in events.event_handlers:
            self.remove_waitable(handler)
            handler.destroy()
        events.event_handlers = []   # destroy_publisher removes them from the node again

    def create_info_subscription(self, msg_type, topic: str,
                                 callback: Callable[[object, dict], None], qos,
                                 **kwargs) -> Subscription:
        """``create_subscription`` of a ``callback(message, info)`` on either executor.

        rclpy 7.1.6's EventsExecutor calls a message-info callback with one argument, the
        (message, info) pair (measured: a two-argument callback fails with "SystemError:
        null argument to internal routine", a one-argument one marked as below gets the
        pair), where the SingleThreadedExecutor unpacks the pair. On the events executor
        the callback is therefore wrapped to unpack it, and the subscription marked as
        taking the info (the type the executor reads; a one-argument callback would be
        given the message alone).
        """
        if self.spin_kind is not LeanExecutor.EVENTS:
            return self.create_subscription(msg_type, topic, callback, qos, **kwargs)
        sub = self.create_subscription(msg_type, topic, lambda pair: callback(*pair), qos,
                                       **kwargs)
        sub._callback_type = Subscription.CallbackType.WithMessageInfo
        return sub


def single(node: Node) -> list[Node]:
    """The parts of a one-node process: the node itself."""
    return [node]


def part_options(owner: Node, kwargs: dict) -> dict:
    """The options a node's own lean part is built with: the owner's context and arguments.

    ``kwargs``: what the owner was built with. A node composed with others in one process
    (:mod:`liepc_guidance.ros.composed`) has arguments of its own (``cli_args``, no global
    ones); its parts get the same, so their namespace and remaps are the owner's, as they
    are in a process of its own through the global arguments.
    """
    out = {"context": owner.context}
    out.update({k: kwargs[k] for k in ("cli_args", "use_global_arguments") if k in kwargs})
    return out


class _Spinner(threading.Thread):
    """One SingleThreadedExecutor spinning ``nodes`` in its own thread, until :meth:`stop`."""

    def __init__(self, nodes: list[Node], done: threading.Event) -> None:
        super().__init__(name="spin " + "+".join(n.get_name() for n in nodes), daemon=True)
        self.executor = self._executor(nodes)
        for node in nodes:
            self.executor.add_node(node)
        self.done = done
        self.error: BaseException | None = None
        self._stopping = False
        self._wake = self._waker(nodes[0])

    def _executor(self, nodes: list[Node]):
        return SingleThreadedExecutor(context=nodes[0].context)

    def _waker(self, node: Node) -> Callable[[], None]:
        # One guard condition to end a blocking spin_once (a spin_once with a timeout
        # builds an rcl timer per call; spin_until_future_complete adds a done callback
        # to its future per call).
        return node.create_guard_condition(lambda: None).trigger

    def _spin(self) -> None:
        self.executor.spin_once()

    def run(self) -> None:
        try:
            while not self._stopping:
                self._spin()
        except ExternalShutdownException:
            pass
        except BaseException as exc:  # noqa: BLE001 - re-raised by run_node's thread
            self.error = exc
        finally:
            self.done.set()   # wakes the main thread either way

    def stop(self) -> None:
        """Make :meth:`run` return after the callback in progress (any thread)."""
        self._stopping = True
        self._wake()


class _EventsSpinner(_Spinner):
    """One EventsExecutor spinning lean ``nodes`` in its own thread, until :meth:`stop`.

    The EventsExecutor takes no guard condition ("Guard conditions not supported"): the
    spin is ended by a future instead, completed by :meth:`stop` (its done callback stops
    the executor's event queue from the calling thread).
    """

    def _executor(self, nodes: list[Node]):
        for node in nodes:
            if list(node.guards):
                raise ValueError(f"node {node.get_name()!r} has guard conditions: the "
                                 f"EventsExecutor cannot spin it ({LEAN_EXECUTOR_ENV}=single)")
        return EventsExecutor(context=nodes[0].context)

    def _waker(self, node: Node) -> Callable[[], None]:
        self._stopped = Future()
        return lambda: self._stopped.done() or self._stopped.set_result(None)

    def _spin(self) -> None:
        self.executor.spin_until_future_complete(self._stopped, EVENTS_SPIN_PERIOD)


def _on_events(node: Node) -> bool:
    """Whether ``node`` is spun by an EventsExecutor (a lean part on its default)."""
    return isinstance(node, LeanNode) and node.spin_kind is LeanExecutor.EVENTS


def _spinner(nodes: list[Node], done: threading.Event) -> _Spinner:
    """The spin thread of ``nodes`` (all of one executor kind: :func:`_on_events`)."""
    return (_EventsSpinner if _on_events(nodes[0]) else _Spinner)(nodes, done)


def spin_groups(nodes: list[Node], shared: bool) -> list[list[Node]]:
    """Which nodes one executor thread spins together: each alone, or one per kind.

    ``shared``: every lean part on the EventsExecutor in one thread, every other node in
    another (composed nodes whose messages to each other then never change threads);
    else one thread per node, as a node process of its own runs them.
    """
    if not shared:
        return [[n] for n in nodes]
    kinds = ([n for n in nodes if not _on_events(n)], [n for n in nodes if _on_events(n)])
    return [group for group in kinds if group]


NodeFactory = tuple[Callable[[], Node], Callable[[Node], list[Node]]]
"""One node of a process: ``factory()`` builds it, ``parts(node)`` lists its rclpy nodes,
the owner first (destroyed last: it holds what the others need)."""


def run_node(factory, name: str, args: list[str] | None = None,
             parts: Callable[[Node], list[Node]] = single) -> int:
    """Initialise rclpy, build the node with ``factory()`` and spin until SIGINT/SIGTERM.

    ``parts(node)``: the rclpy nodes of the process, each spun in its own thread; the
    first is destroyed last (the owner: it holds what the others need).

    Returns the exit code: 0 after a signal, 2 if the node could not be built (bad
    parameters; the reason is printed, no traceback). rclpy's own signal handlers are
    replaced by ones that only set a flag, so that a signal never invalidates the context
    in the middle of a callback; the spin threads then stop and everything is destroyed in
    order. An exception that escapes an executor is raised here after the clean-up.
    ``LIEPC_CPU_AFFINITY`` (:data:`liepc_guidance.processes.CPU_AFFINITY_ENV`) pins the
    process first (a bad value: exit 2). The objects of the start-up are frozen out of the
    garbage collector's scans before spinning (:func:`freeze_startup_objects`).
    """
    return run_nodes([(factory, parts)], name, args)


def run_nodes(nodes: list[NodeFactory], name: str, args: list[str] | None = None,
              shared: bool = False) -> int:
    """:func:`run_node` of several nodes in one process, built in order, destroyed in reverse.

    ``args``: the process's (global) arguments. ``shared``: the threads of
    :func:`spin_groups` (one per executor kind), else one per rclpy node. A node that
    cannot be built: the ones built before it are destroyed, exit 2.
    """
    ensure_localhost_discovery()
    try:
        lean_executor()     # a bad choice is an invalid parameter, before anything starts
        cpus = cpu_affinity()
    except ValueError as exc:
        print(f"{name}: {exc}", file=sys.stderr)
        return 2
    if cpus is not None:
        pin_process(cpus)   # before rclpy.init: the DDS threads inherit it
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    wake = threading.Event()
    previous = {sig: signal.signal(sig, lambda *_: wake.set())
                for sig in (signal.SIGINT, signal.SIGTERM)}
    built: list[Node] = []
    try:
        try:
            for factory, parts in nodes:
                built += parts(factory())
        except (ValueError, ImportError, ParameterException) as exc:
            print(f"{name}: invalid parameters: {exc}", file=sys.stderr)
            for node in reversed(built):
                node.destroy_node()
            return 2
        freeze_startup_objects()
        _spin(built, spin_groups(built, shared), wake)
        return 0
    finally:
        rclpy.try_shutdown()
        for sig, handler in previous.items():
            signal.signal(sig, handler)


def freeze_startup_objects() -> None:
    """Collect once, then keep what the start-up made out of the garbage collector's scans.

    A node's imports and construction (rclpy, numpy, the message packages, the node's
    entities) leave ~35-45 thousand GC-tracked objects that live as long as the process. A
    full collection walks them all: ~40 ms measured (rclpy and the messages imported;
    0.001 ms after ``gc.freeze``), a stall of the spin thread in the middle of a step, i.e.
    of the whole lockstep chain or of a real-time command (issue 17). None happened within
    a 120 s lockstep run; a long one (soak, Monte Carlo, a flight) meets them. ``gc.freeze``
    moves the objects to the permanent generation, which collections skip; what the node
    makes afterwards (missions, routes, per-step garbage) is collected as before (the young
    generations' collections, ~100 gen-0 and ~9 gen-1 per 6000 lockstep steps, cost the
    same). The collection first keeps garbage cycles of the start-up from being frozen.
    """
    gc.collect()
    gc.freeze()


def _spin(nodes: list[Node], groups: list[list[Node]], wake: threading.Event) -> None:
    """Spin ``groups`` in threads until ``wake`` (a signal, a failed thread); clean up.

    ``nodes``: all of them, destroyed in reverse order once every thread has stopped.
    """
    spinners = [_spinner(g, wake) for g in groups]
    try:
        for s in spinners:
            s.start()
        while not wake.wait(0.5):   # a timed wait: signal handlers run in between
            pass
    except KeyboardInterrupt:
        pass
    finally:
        for s in spinners:
            s.stop()
        for s in spinners:
            s.join(JOIN_TIMEOUT)
            s.executor.shutdown(0.0)
        for n in reversed(nodes):
            n.destroy_node()
    errors = [s.error for s in spinners if s.error is not None]
    if errors:
        raise errors[0]
