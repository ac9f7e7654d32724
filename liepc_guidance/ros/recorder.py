"""Recorder node: raw CDR from our topics into a rosbag2 bag (``rosbags``), split for safety.

``recorder --output DIR [--storage mcap|sqlite3] [--compression zstd|none] [--topics T ...]
[--max-bag-duration S] [--max-bag-size BYTES] [--ros-args ...]``

- Subscribes with ``raw=True`` (the CDR bytes are written as received, never re-encoded)
  to the topics of the interface table (:mod:`liepc_guidance.interfaces`) with the QoS
  their publishers use (transient_local for the latched ``mission*`` topics), resolved in
  the node's namespace except ``/clock`` and ``/diagnostics``. A ``--topics`` name that is
  not in the table is subscribed once it appears in the graph, with its advertised type
  and a QoS compatible with its publishers.
- A topic is added to the bag at its first message, with the QoS profiles its publishers
  offer (from the ROS graph) and the Jazzy typestore's message definition.
- Message time = receive time in the node's clock (simulated time with
  ``use_sim_time:=true``).
- Storage: :class:`~liepc_guidance.bags.writer.SplitBagWriter` (one bag directory; closed
  splits are complete files and metadata.yaml is rewritten after each split), by default
  split every 60 s of bag time so that a hard kill loses at most the last minute.
- Writing happens on a background thread fed by a queue, so the executor only copies
  bytes into the queue and never waits for the disk.
- Losses are counted, never hidden: a gap in a publisher's publication sequence numbers
  is a message published but never received (lost to a full socket buffer and a writer
  history that moved on while the recorder was descheduled, or to a full reader queue).
  The counts per topic go into metadata.yaml's ``custom_data`` under :data:`LOSS_KEY`
  (JSON, every recorded topic, zeros included), the diagnostics and the exit report.
  What a sole publisher sent before the first message received (the recorder matched it
  late, or started late) goes under :data:`BEFORE_FIRST_KEY`: not recorded, not lost.
- SIGINT/SIGTERM: the recorder first takes what is still on its way (:meth:`Recorder.drain`),
  then the queue is written, the bag closed, the message count per topic printed, exit
  code 0. Bad arguments or an existing output directory: one-line error, exit code 2.

The test and benchmark harness around this node (synthetic traffic, start/stop, the CPU
benchmark) lives in :mod:`liepc_guidance.tools.bench.recording`.
"""

from __future__ import annotations

import argparse
import importlib
import json
import queue
import signal
import sys
import threading
import time
from collections import deque
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.qos import QoSProfile

from liepc_guidance import interfaces
from liepc_guidance.bags.writer import (
    BEFORE_FIRST_KEY,
    COMPRESSIONS,
    LOSS_KEY,
    STORAGES,
    BagWriteError,
    SplitBagWriter,
)
from liepc_guidance.ros.environment import ensure_localhost_discovery
from liepc_guidance.ros.qos import publisher_qos, subscription_qos

DEFAULT_MAX_BAG_DURATION = 60.0
"""Default split length, s of bag time (0 = never split)."""

RECORD_DEPTH = 10_000
"""Depth of the recorder's subscriptions (the publishers keep 50), messages."""

GRAPH_POLL_PERIOD = 0.5
"""How often the graph is checked for topics whose type is not known yet, s."""

TAKE_BATCH = 500
"""Most further messages taken from one topic's queue per executor wake-up (the topics
take turns; a batch shares the receive time of its first message)."""

DRAIN_TIMEOUT = 5.0
"""Longest wait for messages still on their way after a stop request, s (the bringup
escalates to SIGTERM after 10 s)."""

DRAIN_QUIET = 0.5
"""A drain ends when nothing arrived for this long (the publishers are gone), s."""

LIVE_RATE = 10
"""A topic is live at a stop request if its last LIVE_RATE messages were published within
the second before it (>= 10 Hz: the per-step topics, not statuses or diagnostics)."""


def parse_args(argv: Sequence[str]) -> argparse.Namespace:
    """Command-line options (ROS arguments already removed)."""
    parser = argparse.ArgumentParser(
        prog="recorder", description="Record the guidance and plant topics into a rosbag2 bag.",
        formatter_class=argparse.RawDescriptionHelpFormatter, epilog="""\
exit codes:
  0  stopped by SIGINT/SIGTERM, bag closed (counts printed)
  2  invalid arguments, or the output directory exists and is not empty

examples:
  recorder --output runs/flight1 --ros-args -p use_sim_time:=true
  recorder -o runs/uav1 --storage sqlite3 --ros-args -r __ns:=/uav1
  recorder -o runs/small --topics odom cmd mission/status --max-bag-duration 0
""")
    parser.add_argument("--output", "-o", required=True,
                        help="bag directory to create (must not exist, or be empty)")
    parser.add_argument("--storage", choices=sorted(STORAGES), default="mcap",
                        help="storage plugin (default mcap)")
    parser.add_argument("--compression", choices=COMPRESSIONS, default=None,
                        help="zstd: compressed MCAP chunks (default for mcap; a paper-mission "
                             "bag is several times smaller); none (default for sqlite3)")
    parser.add_argument("--topics", nargs="+", metavar="T",
                        help="topics to record (default: the interface table's topics: "
                             + ", ".join(s.name for s in interfaces.DEFAULT_TOPICS) + ")")
    parser.add_argument("--max-bag-duration", type=float, default=DEFAULT_MAX_BAG_DURATION,
                        metavar="S", help="start a new split every S seconds of bag time "
                        f"(default {DEFAULT_MAX_BAG_DURATION:g}; 0 = one file)")
    parser.add_argument("--max-bag-size", type=int, default=0, metavar="BYTES",
                        help="start a new split after BYTES of message data (default 0 = off)")
    args = parser.parse_args(list(argv))
    if args.max_bag_duration < 0 or args.max_bag_size < 0:
        parser.error("--max-bag-duration and --max-bag-size must be >= 0")
    if args.compression is None:
        args.compression = "zstd" if args.storage == "mcap" else "none"
    elif args.compression != "none" and args.storage != "mcap":
        parser.error(f"--compression {args.compression} needs --storage mcap")
    return args


def message_class(msgtype: str) -> Any:
    """The rclpy message class of ``pkg/msg/Name``."""
    package, kind, name = msgtype.split("/")
    return getattr(importlib.import_module(f"{package}.{kind}"), name)


class BagSink:
    """The background writer: a queue drained by one thread that owns a :class:`SplitBagWriter`.

    The thread opens, writes and closes the bag (SQLite connections may only be used by
    the thread that created them). ``put_topic`` and ``put_message`` are called from the
    executor thread and only enqueue. The constructor returns once the bag is open and
    re-raises the writer's :class:`BagWriteError` if it could not be opened. ``close``
    drains the queue, closes the bag and returns the counts per topic.
    """

    def __init__(self, writer: SplitBagWriter, log: Any) -> None:
        self.writer = writer
        self.log = log
        self.errors = 0
        self._queue: queue.SimpleQueue = queue.SimpleQueue()
        self._handles: dict[str, int] = {}
        self._opened = threading.Event()
        self._failure: BagWriteError | None = None
        self._counts: dict[str, int] = {}
        self._thread = threading.Thread(target=self._run, name="bag-writer", daemon=True)
        self._thread.start()
        self._opened.wait()
        if self._failure is not None:
            self._thread.join()
            raise self._failure

    def put_topic(self, topic: str, msgtype: str, qos: list) -> None:
        """Register ``topic`` (before its first message)."""
        self._queue.put(("topic", topic, msgtype, qos))

    def put_message(self, topic: str, timestamp: int, data: bytes) -> None:
        """Queue one raw message received at ``timestamp`` (ns)."""
        self._queue.put(("msg", topic, timestamp, data))

    def put_custom_data(self, key: str, value: str) -> None:
        """Queue a metadata.yaml ``custom_data`` entry (written when the bag is closed)."""
        self._queue.put(("custom", key, value))

    @property
    def backlog(self) -> int:
        """Messages queued but not yet written."""
        return self._queue.qsize()

    def _run(self) -> None:
        try:
            self.writer.open()
        except BagWriteError as exc:
            self._failure = exc
            return
        finally:
            self._opened.set()
        while (item := self._queue.get()) is not None:
            try:
                if item[0] == "msg":
                    self.writer.write(self._handles[item[1]], item[2], item[3])
                elif item[0] == "custom":
                    self.writer.set_custom_data(item[1], item[2])
                else:
                    self._handles[item[1]] = self.writer.add_topic(item[1], item[2], item[3])
            except (BagWriteError, OSError, KeyError) as exc:
                self.errors += 1
                if self.errors == 1 or self.errors % 1000 == 0:
                    self.log.error(f"bag write failed ({self.errors} so far): {exc}")
        try:
            self._counts = self.writer.close()
        except (BagWriteError, OSError) as exc:
            self.errors += 1
            self.log.error(f"closing the bag failed: {exc}")
            self._counts = self.writer.counts

    def close(self) -> dict[str, int]:
        """Write what is queued, close the bag; messages per topic."""
        self._queue.put(None)
        self._thread.join()
        return self._counts


def _offered_qos(infos: list) -> list:
    """``rosbags`` QoS profiles of the publishers in ``infos`` (TopicEndpointInfo)."""
    from rosbags.interfaces import (
        Qos,
        QosDurability,
        QosHistory,
        QosLiveliness,
        QosReliability,
        QosTime,
    )

    def duration(d: Any) -> QosTime:
        ns = d.nanoseconds
        return QosTime(ns // 10**9, ns % 10**9)

    out = []
    for info in infos:
        q = info.qos_profile
        out.append(Qos(history=QosHistory[q.history.name], depth=q.depth,
                       reliability=QosReliability[q.reliability.name],
                       durability=QosDurability[q.durability.name],
                       deadline=duration(q.deadline), lifespan=duration(q.lifespan),
                       liveliness=QosLiveliness[q.liveliness.name],
                       liveliness_lease_duration=duration(q.liveliness_lease_duration),
                       avoid_ros_namespace_conventions=q.avoid_ros_namespace_conventions))
    return out


def _record_qos(spec: interfaces.TopicSpec) -> QoSProfile:
    """The recorder's subscription QoS for ``spec`` (matches its publishers, deep queue)."""
    # A deep reader queue: DDS keeps receiving (and acknowledging) into it while the
    # executor is busy or descheduled, so a recorder that falls behind for a while
    # (lockstep runs several times faster than real time) catches up without loss.
    return subscription_qos(spec, depth=max(spec.depth, RECORD_DEPTH))


def _discovered_spec(topic: str, msgtype: str, infos: list) -> interfaces.TopicSpec:
    """A topic found in the graph: latched/reliable when all its publishers are."""
    latched = bool(infos) and all(i.qos_profile.durability.name == "TRANSIENT_LOCAL"
                                  for i in infos)
    reliable = bool(infos) and all(i.qos_profile.reliability.name == "RELIABLE"
                                   for i in infos)
    return interfaces.TopicSpec(topic, msgtype, reliable=reliable, transient_local=latched)


def _diagnostics_status(node: Recorder) -> DiagnosticStatus:
    """The recorder's DiagnosticStatus: counts, losses, write errors, backlog, splits."""
    values = [KeyValue(key=f"received {t}", value=str(n)) for t, n in node.received.items()]
    values += [KeyValue(key=f"lost {t}", value=str(n)) for t, n in node.lost.items() if n]
    # publishers matched per subscription: liepc-bringup sends the mission only once the
    # recorder has matched the writers of odom and cmd (a later match misses the start)
    values += [KeyValue(key=f"matched {t}", value=str(sub.get_publisher_count()))
               for t, (_, sub) in node._subs.items()]
    values += [KeyValue(key="write errors", value=str(node.sink.errors)),
               KeyValue(key="queued", value=str(node.sink.backlog)),
               KeyValue(key="splits closed", value=str(node.sink.writer.split_count))]
    level = (DiagnosticStatus.ERROR if node.sink.errors else
             DiagnosticStatus.WARN if any(node.lost.values()) else DiagnosticStatus.OK)
    return DiagnosticStatus(level=level, name="recorder", hardware_id=str(node.output),
                            message=f"recording to {node.output}", values=values)


class Recorder(Node):
    """Subscribes raw, timestamps with the node clock, hands bytes to the sink."""

    def __init__(self, args: argparse.Namespace) -> None:
        super().__init__("recorder")
        ns = self.get_namespace()
        names = args.topics or [s.name for s in interfaces.DEFAULT_TOPICS]
        topics = [self.resolve_topic_name(n) for n in names]
        writer = SplitBagWriter(args.output, args.storage,
                                max_duration=args.max_bag_duration,
                                max_bytes=args.max_bag_size,
                                compression=args.compression)
        self.output = Path(args.output)
        self.sink = BagSink(writer, self.get_logger())
        self.received: dict[str, int] = {}
        # messages a sole publisher sent that never arrived (publication sequence gaps)
        self.lost: dict[str, int] = {}
        # messages a sole publisher sent before the first one received here
        self.before_first: dict[str, int] = {}
        self._last_seq: dict[str, int] = {}
        self._sole_publisher: set[str] = set()
        # source timestamps (ns, system clock) of the last LIVE_RATE messages per topic
        self._sources: dict[str, deque[int]] = {}
        self._taken_at: dict[str, float] = {}  # time.monotonic() of the last take per topic
        self._stop_ns: int | None = None  # time.time_ns() of the stop request (drain)
        self.taken = 0
        self._subs: dict[str, Any] = {}
        self._pending: list[str] = []
        self._warned: set[str] = set()
        for name, topic in zip(names, topics, strict=True):
            spec = interfaces.spec_for(topic, ns) or interfaces.KNOWN_TOPICS.get(name)
            if spec is not None:
                self._subscribe(topic, spec.msgtype, _record_qos(spec))
            else:
                self._pending.append(topic)
        self._diag = self.create_publisher(DiagnosticArray, interfaces.DIAGNOSTICS.name,
                                           publisher_qos(interfaces.DIAGNOSTICS))
        # wall-clock timers: they must tick while simulated time is paused or not started
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(GRAPH_POLL_PERIOD, self._poll_graph, clock=steady)
        self.create_timer(1.0, self._publish_diagnostics, clock=steady)
        self.get_logger().info(
            f"recording {len(names)} topics to {self.output} ({args.storage}, split every "
            f"{args.max_bag_duration:g} s / {args.max_bag_size or 'unlimited'} bytes)")

    def _subscribe(self, topic: str, msgtype: str, qos: QoSProfile) -> None:
        self.received[topic] = 0
        self.lost[topic] = 0
        self._sources[topic] = deque(maxlen=LIVE_RATE)
        self._subs[topic] = (msgtype, self.create_subscription(
            message_class(msgtype), topic, self._callback(topic, msgtype), qos, raw=True))

    def _callback(self, topic: str, msgtype: str) -> Any:
        clock = self.get_clock()

        def on_message(data: bytes, info: dict) -> None:
            stamp = clock.now().nanoseconds
            if self.received[topic] == 0:
                infos = self.get_publishers_info_by_topic(topic)
                self.sink.put_topic(topic, msgtype, _offered_qos(infos))
                if len(infos) == 1:  # count gaps from the first message on, not the first poll
                    self._sole_publisher.add(topic)
            self._take(topic, stamp, data, info)
            # The rest of this topic's queue in the same wake-up, not one executor round
            # (wait set, ready scan) per message: in lockstep the nodes publish a few
            # thousand messages per second, and a recorder that was descheduled has
            # that many queued.
            sub = self._subs[topic][1]
            for _ in range(TAKE_BATCH):
                with sub.handle:
                    taken = sub.handle.take_message(sub.msg_type, sub.raw)
                if taken is None:
                    break
                self._take(topic, stamp, *taken)

        return on_message

    def _take(self, topic: str, stamp: int, data: bytes, info: dict) -> None:
        """One message taken at ``stamp`` (ns, node clock): count it, queue it for the bag.

        While draining, a message published after the stop request only confirms that
        the topic has caught up: the bag ends at the stop, as asked.
        """
        source = info.get("source_timestamp", 0)
        self._sources[topic].append(source)
        self._taken_at[topic] = time.monotonic()
        self.taken += 1
        self._count_gap(topic, info.get("publication_sequence_number"))
        if self._stop_ns is not None and source >= self._stop_ns:
            return
        self.received[topic] += 1
        self.sink.put_message(topic, stamp, data)

    def _count_gap(self, topic: str, seq: int | None) -> None:
        """Count skipped publication sequence numbers (only with a single publisher).

        The sequence numbers are per publisher and the message info does not say which
        publisher sent a message, so with several publishers gaps are not counted.
        """
        if seq is None:
            return
        last = self._last_seq.get(topic)
        self._last_seq[topic] = seq
        if last is None and seq > 1 and topic in self._sole_publisher:
            # published before the recorder matched its writer: not recorded, not lost
            self.before_first[topic] = seq - 1
        if last is not None and seq > last + 1 and topic in self._sole_publisher:
            self.lost[topic] += seq - last - 1

    def _poll_graph(self) -> None:
        graph = dict(self.get_topic_names_and_types())
        self._sole_publisher = {t for t in self._subs if self.count_publishers(t) == 1}
        for topic, (msgtype, _) in self._subs.items():
            types = graph.get(topic, [])
            if types and msgtype not in types and topic not in self._warned:
                self._warned.add(topic)
                self.get_logger().warning(f"{topic} is published as {types}, recorded "
                                          f"as {msgtype}: those messages are not recorded")
        for topic in list(self._pending):
            if topic not in graph:
                continue
            self._pending.remove(topic)
            msgtype = graph[topic][0]
            spec = _discovered_spec(topic, msgtype,
                                    self.get_publishers_info_by_topic(topic))
            try:
                self._subscribe(topic, msgtype, _record_qos(spec))
            except (ImportError, AttributeError, ValueError) as exc:
                self.get_logger().error(f"cannot record {topic} ({msgtype}): {exc}")

    def _publish_diagnostics(self) -> None:
        msg = DiagnosticArray(status=[_diagnostics_status(self)])
        msg.header.stamp = self.get_clock().now().to_msg()
        self._diag.publish(msg)

    def drain(self, executor: Any, timeout: float = DRAIN_TIMEOUT) -> float:
        """Take the messages still on their way at a stop request; returns the seconds spent.

        A recorder on a loaded machine is behind when it is stopped: messages wait in its
        reader queues and socket buffers, and writers still hold some to resend. Stopped
        while its publishers run, it takes until every topic that was live at the stop
        (:data:`LIVE_RATE` messages published in the second before it) has delivered one
        published after it: a reliable reader delivers in publication order, so everything
        published before the stop has then been received or counted as a sequence gap.
        (The rare topics of the same publishers arrive on the same sockets, in between.)
        A topic on which nothing arrived for :data:`DRAIN_QUIET` s is done too (its
        publisher stopped publishing, e.g. guidance/* after the mission, or is gone).
        At most ``timeout`` s. Messages published after the stop are taken, not written:
        the bag ends at the stop request.
        """
        start = time.monotonic()
        self._stop_ns = stop_ns = time.time_ns()
        live = {t for t, ns in self._sources.items()
                if len(ns) == LIVE_RATE and ns[0] > stop_ns - 1_000_000_000}
        while (now := time.monotonic()) - start < timeout:
            # done with a topic once it delivered a message published after the stop, or
            # nothing arrived on it for DRAIN_QUIET s (its publisher stopped or is gone)
            live = {t for t in live if self._sources[t][-1] < stop_ns
                    and now - self._taken_at[t] < DRAIN_QUIET}
            if not live:
                break
            executor.spin_once(timeout_sec=0.02)
        return time.monotonic() - start

    def finish(self) -> dict[str, int]:
        """Write the loss counts into the bag's metadata, close it; messages per topic."""
        self.sink.put_custom_data(LOSS_KEY, json.dumps(self.lost, sort_keys=True))
        self.sink.put_custom_data(BEFORE_FIRST_KEY,
                                  json.dumps(self.before_first, sort_keys=True))
        return self.sink.close()


def make_recorder_node(args: argparse.Namespace) -> Recorder:
    """Build the recorder node (rclpy must be initialised)."""
    return Recorder(args)


def _report(output: str, counts: dict[str, int], errors: int, lost: dict[str, int],
            before: dict[str, int]) -> None:
    total = sum(counts.values())
    print(f"recorder: wrote {total} messages to {output}", flush=True)
    for topic, n in sorted(counts.items()):
        gap = f" (lost {lost[topic]}: publication sequence gaps)" if lost.get(topic) else ""
        late = (f" ({before[topic]} published before the first received)"
                if before.get(topic) else "")
        print(f"  {topic}: {n}{gap}{late}", flush=True)
    if any(lost.values()):
        print(f"recorder: warning: {sum(lost.values())} messages were published but never "
              "received (the recorder fell behind)", file=sys.stderr, flush=True)
    if errors:
        print(f"recorder: {errors} messages could not be written", file=sys.stderr, flush=True)


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``recorder``; returns the exit code."""
    ensure_localhost_discovery()
    import rclpy
    from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
    from rclpy.signals import SignalHandlerOptions
    from rclpy.utilities import remove_ros_args

    argv = list(sys.argv if argv is None else argv)
    try:
        args = parse_args(remove_ros_args(argv)[1:])
    except SystemExit as exc:
        return int(exc.code or 0)
    from rclpy.exceptions import InvalidTopicNameException
    from rclpy.validate_topic_name import validate_topic_name

    try:
        for name in args.topics or ():
            validate_topic_name(name)
    except InvalidTopicNameException as exc:
        print(f"recorder: error: {name!r}: {str(exc).splitlines()[0].rstrip(':')}",
              file=sys.stderr)
        return 2
    # Our own signal handlers (rclpy's would shut the context down at once): a stop
    # request ends the spin, then the recorder drains what is still on its way.
    rclpy.init(args=argv, signal_handler_options=SignalHandlerOptions.NO)
    stop = threading.Event()
    previous = {sig: signal.signal(sig, lambda *_: stop.set())
                for sig in (signal.SIGINT, signal.SIGTERM)}
    try:
        node = make_recorder_node(args)
    except BagWriteError as exc:
        print(f"recorder: error: {exc}", file=sys.stderr)
        rclpy.try_shutdown()
        return 2
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    try:
        while not stop.is_set():
            executor.spin_once(timeout_sec=0.1)
        before = node.taken
        spent = node.drain(executor)
        print(f"recorder: stop requested: took {node.taken - before} more messages in "
              f"{spent:.2f} s", flush=True)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)
        counts = node.finish()
        _report(args.output, counts, node.sink.errors, node.lost, node.before_first)
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
