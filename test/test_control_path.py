"""The control paths in lean nodes of their own (issue 17): structure, spin loop, threads.

In-process parts use a context of their own (global arguments as a node process would get
them); the DDS part runs the nodes as processes like test_nodes.py.
"""

import threading
import time
import uuid
from pathlib import Path

import pytest

rclpy = pytest.importorskip("rclpy")
from rclpy.clock import Clock, ClockType  # noqa: E402
from rclpy.context import Context  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.node import Node  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402

from liepc_guidance.ros import runtime  # noqa: E402
from liepc_guidance.ros.control_path import CONTROL_SUFFIX  # noqa: E402
from liepc_guidance.ros.runtime import LeanNode  # noqa: E402

pytestmark = pytest.mark.ros
CONFIG = Path(__file__).resolve().parent.parent / "config"
STEADY = Clock(clock_type=ClockType.STEADY_TIME)   # the contexts run on sim time


def _context(*args: str) -> Context:
    """A context initialised like a node process's, in a namespace of its own."""
    ctx = Context()
    rclpy.init(context=ctx, args=["--ros-args", *args, "-r",
                                  f"__ns:=/t{uuid.uuid4().hex[:8]}"])
    return ctx


@pytest.fixture
def context():
    """A guidance node process's context: its parameters, sim time, no resume file."""
    ctx = _context("--params-file", str(CONFIG / "guidance.yaml"), "-p", "use_sim_time:=true",
                   "-p", "resume_file:=''")
    yield ctx
    rclpy.try_shutdown(context=ctx)


@pytest.fixture
def lockstep_context():
    """A lockstep plant process's context."""
    ctx = _context("--params-file", str(CONFIG / "sim.yaml"), "-p", "lockstep:=true",
                   "-p", "realtime_factor:=0.0")
    yield ctx
    rclpy.try_shutdown(context=ctx)


def _entities(node: Node) -> dict[str, int]:
    """What the node puts into an executor's wait set, by kind."""
    return {"subscriptions": len(list(node.subscriptions)), "timers": len(list(node.timers)),
            "services": len(list(node.services)), "clients": len(list(node.clients)),
            "guards": len(list(node.guards)), "waitables": len(list(node.waitables))}


def test_a_lean_node_waits_on_nothing_but_what_it_creates(context):
    node = LeanNode("lean", context=context)
    try:
        assert _entities(node) == dict.fromkeys(
            ("subscriptions", "timers", "services", "clients", "guards", "waitables"), 0)
        # the process asked for sim time, the lean node does not subscribe /clock for it
        assert node.get_parameter("use_sim_time").value is False
        assert node.get_namespace() != "/"     # remaps still apply
    finally:
        node.destroy_node()     # the removed /parameter_events handlers are not removed twice


def test_the_guidance_control_path_waits_on_odometry_and_the_clock_only(context):
    from liepc_guidance.ros.guidance_node import GuidanceNode

    node = GuidanceNode(context=context)
    try:
        control = node.control
        assert control.get_name() == node.get_name() + CONTROL_SUFFIX
        assert _entities(control) == {"subscriptions": 2, "timers": 0, "services": 0,
                                      "clients": 0, "guards": 0, "waitables": 0}
        assert {s.topic_name for s in control.subscriptions} == {
            node.get_namespace() + "/odom", "/clock"}
        assert {p.topic_name.rsplit("/", 1)[-1] for p in control.publishers} >= {"cmd"}
        # everything else stays with the node: parameters, missions, timers
        mine = _entities(node)
        assert mine["services"] >= 6 and mine["timers"] >= 2
        assert "/clock" not in {s.topic_name for s in node.subscriptions}
        assert not [p for p in node.publishers if p.topic_name.endswith("/cmd")]
        # the node's clock still runs on sim time, set by the control path's /clock
        assert node.get_clock().ros_time_is_active
        from rosgraph_msgs.msg import Clock as ClockMsg
        clock_sub = next(s for s in control.subscriptions if s.topic_name == "/clock")
        assert control.sim_now_ns() == 0 == node.get_clock().now().nanoseconds
        msg = ClockMsg()
        msg.clock.sec, msg.clock.nanosec = 42, 123_456_789
        clock_sub.callback(msg)
        assert node.get_clock().now().nanoseconds == 42_123_456_789
        # the gate's clock: the same integer as the node's clock, kept from the /clock
        assert control.sim_now_ns() == 42_123_456_789
        msg.clock.sec = 43
        clock_sub.callback(msg)
        assert control.sim_now_ns() == node.get_clock().now().nanoseconds == 43_123_456_789
        node.set_parameters([Parameter("use_sim_time", value=False)])   # wall time again
        assert not node.get_clock().ros_time_is_active
        assert abs(control.sim_now_ns() - time.time_ns()) < 5e9
    finally:
        node.control.destroy_node()
        node.destroy_node()


def test_the_analysis_topics_follow_their_listeners_within_the_recheck_period(context):
    from geometry_msgs.msg import PoseStamped

    from liepc_guidance.ros.control_path import LISTENERS_RECHECK_S
    from liepc_guidance.ros.guidance_node import GuidanceNode

    node = GuidanceNode(context=context)
    listener = Node("analysis_listener", context=context)
    try:
        control = node.control
        assert control._analysis_listened() is False
        listener.create_subscription(PoseStamped, node.get_namespace() + "/guidance/reference",
                                     lambda _: None, 10)
        deadline = time.monotonic() + 10.0
        while control._ref_pub.get_subscription_count() == 0 and time.monotonic() < deadline:
            time.sleep(0.01)
        assert control._ref_pub.get_subscription_count() == 1
        asked = control._listened_at
        if time.monotonic() - asked < LISTENERS_RECHECK_S:   # within the period: reused
            assert control._analysis_listened() is False
        time.sleep(LISTENERS_RECHECK_S)
        assert control._analysis_listened() is True         # asked again after it
        assert control._listened_at > asked
    finally:
        listener.destroy_node()
        node.control.destroy_node()
        node.destroy_node()


def test_the_plant_loop_waits_on_commands_only(lockstep_context):
    from sim_node.sim_node import SimNode

    node = SimNode(context=lockstep_context)
    try:
        assert _entities(node.io) == {"subscriptions": 1, "timers": 0, "services": 0,
                                      "clients": 0, "guards": 0, "waitables": 0}
        assert len(list(node.timers)) == 2     # diagnostics and the lockstep watchdog
    finally:
        node.io.destroy_node()
        node.destroy_node()


# -- the spin loop ----------------------------------------------------------------------------
def _run_spin(nodes, wake, shared: bool = False) -> threading.Thread:
    errors: list[BaseException] = []

    def target():
        try:
            runtime._spin(nodes, runtime.spin_groups(nodes, shared), wake)
        except BaseException as exc:  # noqa: BLE001 - the test reads it
            errors.append(exc)

    thread = threading.Thread(target=target)
    thread.errors = errors
    thread.start()
    return thread


def test_each_part_is_served_by_its_own_thread_and_all_stop_together(context):
    a, b = Node("part_a", context=context), Node("part_b", context=context)
    seen: dict[str, set[str]] = {"a": set(), "b": set()}
    a.create_timer(0.01, lambda: seen["a"].add(threading.current_thread().name), clock=STEADY)
    b.create_timer(0.01, lambda: seen["b"].add(threading.current_thread().name), clock=STEADY)
    wake = threading.Event()
    thread = _run_spin([a, b], wake)
    deadline = time.monotonic() + 10.0
    while not (seen["a"] and seen["b"]) and time.monotonic() < deadline:
        time.sleep(0.01)
    wake.set()
    thread.join(10.0)
    assert not thread.is_alive() and not thread.errors
    assert seen["a"] and seen["b"] and seen["a"].isdisjoint(seen["b"])
    assert a.handle is None or not list(a.timers)   # destroyed by the loop
    assert context.ok()    # rclpy's shutdown is run_node's, after the loop


def test_shared_threads_spin_every_lean_part_on_one_and_the_nodes_proper_on_another(
        context, monkeypatch):
    # A composed process (ros/composed.py): the lean parts' messages never change threads.
    monkeypatch.delenv(runtime.LEAN_EXECUTOR_ENV, raising=False)
    nodes = [Node("proper_a", context=context), LeanNode("lean_a", context=context),
             Node("proper_b", context=context), LeanNode("lean_b", context=context)]
    seen: dict[str, set[str]] = {n.get_name(): set() for n in nodes}
    for n in nodes:
        n.create_timer(0.01, lambda n=n: seen[n.get_name()].add(
            threading.current_thread().name), clock=STEADY)
    assert [[n.get_name() for n in g] for g in runtime.spin_groups(nodes, True)] == [
        ["proper_a", "proper_b"], ["lean_a", "lean_b"]]
    wake = threading.Event()
    thread = _run_spin(nodes, wake, shared=True)
    deadline = time.monotonic() + 10.0
    while not all(seen.values()) and time.monotonic() < deadline:
        time.sleep(0.01)
    wake.set()
    thread.join(10.0)
    assert not thread.is_alive() and not thread.errors
    assert seen["lean_a"] == seen["lean_b"] and seen["proper_a"] == seen["proper_b"]
    assert len(seen["lean_a"]) == 1 and seen["lean_a"].isdisjoint(seen["proper_a"])


def test_an_exception_that_escapes_a_part_stops_the_process_and_is_raised(context):
    a, b = Node("part_ok", context=context), Node("part_bad", context=context)

    def boom():
        raise RuntimeError("escaped")

    b.create_timer(0.01, boom, clock=STEADY)
    thread = _run_spin([a, b], threading.Event())
    thread.join(10.0)
    assert not thread.is_alive()
    assert len(thread.errors) == 1 and "escaped" in str(thread.errors[0])


def test_a_blocking_spin_builds_no_timer_per_call(context):
    # spin_once() without a timeout: no rcl timer per call (spin_once(0.1) made one each).
    node = Node("blocking", context=context)
    spinner = runtime._Spinner([node], threading.Event())
    calls: list[float] = []
    original = spinner.executor.spin_once
    spinner.executor.spin_once = lambda *a, **k: (calls.append(a[0] if a else
                                                               k.get("timeout_sec")),
                                                  original(*a, **k))
    spinner.start()
    time.sleep(0.2)
    spinner.stop()
    spinner.join(5.0)
    assert not spinner.is_alive() and calls and all(c is None for c in calls)
    spinner.executor.shutdown(0.0)
    node.destroy_node()
    assert isinstance(spinner.executor, SingleThreadedExecutor)


# -- the lean parts' executor (EventsExecutor by default, LIEPC_LEAN_EXECUTOR) -----------------
def test_lean_parts_get_the_events_executor_unless_single_is_chosen(context, monkeypatch):
    from rclpy.impl.implementation_singleton import rclpy_implementation

    monkeypatch.delenv(runtime.LEAN_EXECUTOR_ENV, raising=False)
    lean, proper = LeanNode("lean_ev", context=context), Node("proper_ev", context=context)
    events_type = rclpy_implementation.EventsExecutor   # what rclpy.experimental returns
    spinners = [runtime._spinner([n], threading.Event()) for n in (lean, proper)]
    assert isinstance(spinners[0].executor, events_type)
    assert isinstance(spinners[1].executor, SingleThreadedExecutor)   # guard conditions etc.
    monkeypatch.setenv(runtime.LEAN_EXECUTOR_ENV, "single")
    single = LeanNode("lean_single", context=context)
    spinners.append(runtime._spinner([single], threading.Event()))
    assert single.spin_kind is runtime.LeanExecutor.SINGLE
    assert isinstance(spinners[2].executor, SingleThreadedExecutor)
    for s, n in zip(spinners, (lean, proper, single), strict=True):
        s.executor.shutdown(0.0)
        n.destroy_node()


def test_a_bad_lean_executor_choice_is_named_and_exits_2(monkeypatch, capsys):
    monkeypatch.setenv(runtime.LEAN_EXECUTOR_ENV, "multi")
    with pytest.raises(ValueError, match="LIEPC_LEAN_EXECUTOR='multi'.*events, single"):
        runtime.lean_executor()
    assert runtime.run_node(lambda: pytest.fail("built"), "x", []) == 2
    assert "LIEPC_LEAN_EXECUTOR" in capsys.readouterr().err


def test_a_bad_cpu_affinity_is_named_and_exits_2(monkeypatch, capsys):
    monkeypatch.setenv("LIEPC_CPU_AFFINITY", "4096")
    assert runtime.run_node(lambda: pytest.fail("built"), "x", []) == 2
    assert "LIEPC_CPU_AFFINITY='4096'" in capsys.readouterr().err


def test_the_start_up_objects_are_frozen_out_of_the_collections_before_spinning(monkeypatch):
    import gc
    import weakref

    class Cycle:
        pass

    made = [[i] for i in range(1000)]          # tracked objects of the "start-up"
    garbage = Cycle()
    garbage.me = garbage                        # a reference cycle: only the collector frees it
    gone = weakref.ref(garbage)
    del garbage
    frozen_when_spun = []
    monkeypatch.setattr(runtime, "_spin",
                        lambda nodes, groups, wake: frozen_when_spun.append(
                            gc.get_freeze_count()))
    try:
        assert runtime.run_node(lambda: object(), "x", []) == 0
        assert frozen_when_spun and frozen_when_spun[0] >= len(made)
        assert gone() is None                   # collected first, not frozen
        tracked = {id(o) for o in gc.get_objects()}
        assert not any(id(m) in tracked for m in made)   # skipped by every collection
        later = [[1]]
        assert any(o is later for o in gc.get_objects())  # what comes after is collected
    finally:
        gc.unfreeze()


def test_the_events_executor_refuses_a_lean_node_with_a_guard_condition(context, monkeypatch):
    monkeypatch.delenv(runtime.LEAN_EXECUTOR_ENV, raising=False)
    node = LeanNode("lean_gc", context=context)
    node.create_guard_condition(lambda: None)
    with pytest.raises(ValueError, match="guard conditions.*LIEPC_LEAN_EXECUTOR=single"):
        runtime._spinner([node], threading.Event())
    node.destroy_node()


@pytest.mark.parametrize("kind", runtime.LEAN_EXECUTORS)
def test_a_lean_part_gets_messages_with_their_info_and_stops_at_once(context, monkeypatch,
                                                                     kind):
    from std_msgs.msg import Int32

    monkeypatch.setenv(runtime.LEAN_EXECUTOR_ENV, kind.value)
    node, talker = LeanNode("lean_info", context=context), Node("talker", context=context)
    got: list[tuple] = []
    node.create_info_subscription(Int32, "info_t", lambda m, i: got.append((m, i)), 10,
                                  raw=True)
    ticks: list[float] = []
    node.create_timer(0.02, lambda: ticks.append(time.monotonic()), clock=STEADY)
    pub = talker.create_publisher(Int32, "info_t", 10)
    spinner = runtime._spinner([node], threading.Event())
    spinner.start()
    deadline = time.monotonic() + 10.0
    while pub.get_subscription_count() == 0 and time.monotonic() < deadline:
        time.sleep(0.01)
    for k in range(5):
        pub.publish(Int32(data=k))
    while len(got) < 5 and time.monotonic() < deadline:
        time.sleep(0.01)
    time.sleep(0.3)
    t0 = time.monotonic()
    spinner.stop()
    spinner.join(5.0)
    stopped = time.monotonic() - t0
    assert not spinner.is_alive() and spinner.error is None
    assert stopped < 0.2            # not a spin period (runtime.EVENTS_SPIN_PERIOD) later
    assert [m[-4:] for m, _ in got] == [   # CDR: the int32 last, little endian
        k.to_bytes(4, "little") for k in range(5)]
    assert all(i["source_timestamp"] > 0 for _, i in got)
    # the 50 Hz timer kept its rate (first tick after ~20 ms, then every 20 ms)
    assert len(ticks) >= 10 and 45.0 < (len(ticks) - 1) / (ticks[-1] - ticks[0]) < 55.0
    spinner.executor.shutdown(0.0)
    node.destroy_node()
    talker.destroy_node()


@pytest.mark.parametrize("kind", runtime.LEAN_EXECUTORS)
def test_a_lean_part_ends_on_an_external_shutdown(monkeypatch, kind):
    monkeypatch.setenv(runtime.LEAN_EXECUTOR_ENV, kind.value)
    ctx = _context()
    node = LeanNode("lean_shutdown", context=ctx)
    done = threading.Event()
    spinner = runtime._spinner([node], done)
    spinner.start()
    time.sleep(0.2)
    rclpy.shutdown(context=ctx)       # ExternalShutdownException in the spin: a clean end
    assert done.wait(2.0)
    spinner.join(5.0)
    assert not spinner.is_alive() and spinner.error is None
    spinner.executor.shutdown(0.0)
    node.destroy_node()
