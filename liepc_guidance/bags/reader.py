"""Reading our bags into numpy time series (rosbags ``AnyReader``), for analysis and tests.

:func:`read_bag` opens a rosbag2 bag (a directory with metadata.yaml, split or not, MCAP
or SQLite; or a single ``.mcap``/``.db3`` file), finds one vehicle's topics (``odom`` and,
in the same namespace, ``cmd``, ``guidance/reference``, ``guidance/error``,
``mission/status``, ``mission/active``, ``mission``) and returns a
:class:`RecordedFlight` whose :class:`~liepc_guidance.core.metrics.FlightSeries` has one row per
control update, like the offline simulator's result.

Alignment: every ``cmd`` answers one odometry message and carries its stamp, and
``guidance/reference`` and ``guidance/error`` carry it too, so rows are joined on the
header stamp (exactly, in ns); the state is the odometry with that stamp. Mission status
(a DiagnosticStatus, no header) carries the odometry stamp of its update as the key-value
``stamp_ns``: the status is put there, whatever order the recorder received it in. A
status without one (older bags) belongs to the update of the last ``cmd`` before it in the
bag's message order (the recorder's receive order; bag times under simulated time are too
coarse to tell), without commands to the last odometry before it. Time 0 is the first
control update. Gaps in the odometry stamps (messages the recorder never received) are
reported in :attr:`RecordedFlight.warnings`.

Speed: a one-hour bag at 50 Hz holds about 900,000 messages. The fixed-layout messages
(Odometry, Vector3Stamped, PoseStamped) are decoded by :func:`decode_stamped_floats`,
which reads only the stamp and the float64 fields with ``struct`` (the codec
:mod:`liepc_guidance.cdr` the nodes share; about 1 us per message instead of about 10 us
for a full ``deserialize_cdr``); a test checks it against the
``rosbags`` deserializer. Big-endian data falls back to ``deserialize_cdr``.
"""

from __future__ import annotations

import json
import struct
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import yaml
from rosbags.highlevel import AnyReader
from rosbags.rosbag2 import Reader
from tqdm import tqdm

from liepc_guidance import cdr, interfaces
from liepc_guidance.bags.writer import BEFORE_FIRST_KEY, LOSS_KEY, jazzy_typestore
from liepc_guidance.core.events import Event
from liepc_guidance.core.metrics import FlightSeries
from liepc_guidance.core.mission import Mission, MissionError, parse_mission


class BagError(RuntimeError):
    """A bag cannot be used for analysis; the message names the bag and the problem."""


FLOAT_FIELDS = {
    "nav_msgs/msg/Odometry": cdr.ODOMETRY_FLOATS,   # position 3, orientation 4, twist 6
    "geometry_msgs/msg/Vector3Stamped": 3,
    "geometry_msgs/msg/PoseStamped": 7,
}
"""How many float64 values :func:`decode_stamped_floats` returns per message type."""

_ODOM_TWIST_OFFSET = cdr.ODOM_TWIST_OFFSET
_after_string = cdr.string_end


def decode_stamped_floats(data: bytes | memoryview, msgtype: str) -> tuple[int, tuple]:
    """(stamp in ns, float64 fields) of a little-endian CDR message of ``msgtype``.

    Odometry: position xyz, orientation xyzw, twist linear xyz, twist angular xyz
    (:func:`liepc_guidance.cdr.decode_odometry`). Vector3Stamped: x, y, z. PoseStamped:
    position xyz, orientation xyzw.
    """
    if msgtype == "nav_msgs/msg/Odometry":
        stamp, _, _, values = cdr.decode_odometry(data)
        return stamp, values
    if msgtype == "geometry_msgs/msg/Vector3Stamped":
        stamp, _, values = cdr.decode_vector3_stamped(data)
        return stamp, values
    offset = (_after_string(data, 8) + 7) & ~7
    return cdr.stamp_ns(data), struct.unpack_from("<7d", data, 4 + offset)


def _layout(data: bytes, msgtype: str) -> tuple[tuple[int, ...], int, int]:
    """(offsets of the string-length fields, offset of the first float, pose->twist gap)."""
    lengths = [12]
    offset = _after_string(data, 8)
    if msgtype == "nav_msgs/msg/Odometry":
        lengths.append(4 + ((offset + 3) & ~3))
        offset = _after_string(data, offset)
    return tuple(lengths), 4 + ((offset + 7) & ~7), _ODOM_TWIST_OFFSET


def decode_batch(datas: list[bytes], msgtype: str) -> tuple[np.ndarray, np.ndarray]:
    """(stamps in ns, n x FLOAT_FIELDS floats) of many messages of one ``msgtype``.

    Messages of one topic nearly always share one layout (the same frame ids, so the same
    length); each group of equal layout is decoded at once from a 2-D byte array. Rows
    whose string lengths differ from the group's first row, and big-endian data, go
    through the per-message decoders instead.
    """
    n, width = len(datas), FLOAT_FIELDS[msgtype]
    stamps = np.zeros(n, np.int64)
    values = np.zeros((n, width))
    if n == 0:
        return stamps, values
    sizes = np.fromiter(map(len, datas), np.int64, n)
    for size in np.unique(sizes):
        rows = np.flatnonzero(sizes == size)
        block = np.frombuffer(b"".join([datas[i] for i in rows]), np.uint8).reshape(-1, size)
        first = datas[rows[0]]
        fixed = first[1] == 1  # little-endian CDR
        if fixed:
            fields, start, gap = _layout(first, msgtype)
            fixed = all((block[:, f:f + 4] == block[0, f:f + 4]).all() for f in fields)
        if not fixed:
            for i in rows:
                decoded = (decode_stamped_floats(datas[i], msgtype) if datas[i][1] == 1
                           else _decode_slow(datas[i], msgtype))
                stamps[i], values[i] = decoded[0], decoded[1]
            continue
        sec = block[:, 4:8].copy().view("<i4")[:, 0].astype(np.int64)
        nsec = block[:, 8:12].copy().view("<u4")[:, 0].astype(np.int64)
        stamps[rows] = sec * 1_000_000_000 + nsec
        if msgtype == "nav_msgs/msg/Odometry":
            pose = block[:, start:start + 56].copy().view("<f8")
            twist = block[:, start + gap:start + gap + 48].copy().view("<f8")
            values[rows] = np.hstack([pose, twist])
        else:
            values[rows] = block[:, start:start + 8 * width].copy().view("<f8")
    return stamps, values


def _decode_slow(data: bytes, msgtype: str) -> tuple[int, tuple]:
    msg = jazzy_typestore().deserialize_cdr(data, msgtype)
    stamp = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
    if msgtype == "nav_msgs/msg/Odometry":
        p, q = msg.pose.pose.position, msg.pose.pose.orientation
        v, w = msg.twist.twist.linear, msg.twist.twist.angular
        return stamp, (p.x, p.y, p.z, q.x, q.y, q.z, q.w, v.x, v.y, v.z, w.x, w.y, w.z)
    if msgtype == "geometry_msgs/msg/PoseStamped":
        p, q = msg.pose.position, msg.pose.orientation
        return stamp, (p.x, p.y, p.z, q.x, q.y, q.z, q.w)
    return stamp, (msg.vector.x, msg.vector.y, msg.vector.z)


def yaw_pitch_roll(quat: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """ZYX Euler angles (rad) of quaternions (n x 4, x y z w), vectorised."""
    x, y, z, w = quat.T
    yaw = np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    pitch = np.arcsin(np.clip(2 * (w * y - z * x), -1.0, 1.0))
    roll = np.arctan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    return yaw, pitch, roll


@dataclass
class Stamped:
    """Decoded fixed-layout messages of one topic.

    ``seq``: position in the bag's message order; ``bag_ns``: bag time; ``stamp_ns``: header
    stamp (both ns); ``values``: the float fields (:data:`FLOAT_FIELDS`).
    """

    seq: np.ndarray
    bag_ns: np.ndarray
    stamp_ns: np.ndarray
    values: np.ndarray

    @classmethod
    def empty(cls, width: int) -> Stamped:
        """No messages."""
        return cls(np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros(0, np.int64),
                   np.zeros((0, width)))


@dataclass
class StatusRecord:
    """One ``mission/status`` message (``t`` in s on the flight's time axis)."""

    t: float
    level: int
    message: str
    values: dict[str, str]


@dataclass
class RecordedFlight:
    """A flight read from a bag.

    ``series`` is on the control-update grid; ``odom_t``/``odom_state`` hold every
    odometry message (also before the first and after the last command), for plots.
    ``recorder_lost`` / ``recorder_before_first``: the recorder's own counts per topic
    (metadata.yaml ``custom_data``; None for bags that do not carry them).
    """

    name: str
    path: Path
    namespace: str
    series: FlightSeries
    odom_t: np.ndarray
    odom_state: np.ndarray
    status: list[StatusRecord]
    mission_document: str | None
    topic_counts: dict[str, int]
    time_origin_ns: int
    warnings: list[str] = field(default_factory=list)
    recorder_lost: dict[str, int] | None = None
    recorder_before_first: dict[str, int] | None = None

    def mission(self, min_turn_radius: float = 0.0) -> Mission | None:
        """The recorded mission parsed by the core's parser (None if absent or invalid)."""
        if self.mission_document is None:
            return None
        try:
            return parse_mission(self.mission_document, min_turn_radius)
        except MissionError as exc:
            self.warnings.append(f"recorded mission does not parse: {exc}")
            return None


def _is_bag(path: Path) -> bool:
    if path.is_dir():
        return (path / "metadata.yaml").is_file()
    return path.is_file() and path.suffix in (".mcap", ".db3")


def _broken_file(path: Path) -> str | None:
    """Which storage file of a bag directory does not open, and why (None if all do)."""
    if not path.is_dir():
        return None
    try:
        info = yaml.safe_load((path / "metadata.yaml").read_text(encoding="utf-8"))
        files = info["rosbag2_bagfile_information"]["relative_file_paths"]
    except (OSError, yaml.YAMLError, KeyError, TypeError) as exc:
        return f"metadata.yaml is unreadable ({exc})"
    for name in files:
        file = path / Path(name).name
        if not file.exists():
            return f"storage file {file.name} listed in metadata.yaml is missing"
        try:
            with Reader(file):
                pass
        except Exception as exc:  # noqa: BLE001 - any failure: name the file
            return f"storage file {file.name} is truncated or corrupt ({exc})"
    return None


def _pick_namespace(reader: AnyReader, path: Path, namespace: str | None) -> str:
    odom = interfaces.ODOM
    if namespace is not None:
        want = odom.resolved(namespace)
        if not any(c.topic == want for c in reader.connections):
            raise BagError(f"{path}: no {want} topic in the bag")
        return namespace.strip("/")
    found = sorted({c.topic for c in reader.connections
                    if c.msgtype == odom.msgtype and c.topic.endswith("/odom")})
    if not found:
        topics = ", ".join(sorted({c.topic for c in reader.connections})) or "none"
        raise BagError(f"{path}: no odometry topic (.../odom, nav_msgs/msg/Odometry) in the "
                       f"bag; it has: {topics}")
    if len(found) > 1:
        raise BagError(f"{path}: several vehicles ({', '.join(found)}); choose one with "
                       "--namespace")
    return found[0][: -len("/odom")].strip("/")


_ROLES = {
    "odom": interfaces.ODOM, "cmd": interfaces.CMD, "reference": interfaces.REFERENCE,
    "error": interfaces.ERROR, "status": interfaces.MISSION_STATUS,
    "mission": interfaces.MISSION, "active": interfaces.MISSION_ACTIVE,
}


def _connections(reader: AnyReader, path: Path, namespace: str) -> dict[str, list]:
    out: dict[str, list] = {}
    for role, spec in _ROLES.items():
        topic = spec.resolved(namespace)
        conns = [c for c in reader.connections if c.topic == topic]
        wrong = [c.msgtype for c in conns if c.msgtype != spec.msgtype]
        if wrong:
            raise BagError(f"{path}: topic {topic} has type {wrong[0]}, expected {spec.msgtype}")
        if conns:
            out[role] = conns
    return out


def _read_messages(reader: AnyReader, path: Path, roles: dict[str, list],
                   progress: bool) -> tuple[dict[str, Stamped], list, str | None]:
    role_of = {c.id: role for role, conns in roles.items() for c in conns}
    conns = [c for cs in roles.values() for c in cs]
    raw: dict[str, list] = {r: [] for r in ("odom", "cmd", "reference", "error")}
    status: list = []
    missions: list[tuple[int, str, str]] = []
    ts = jazzy_typestore()
    total = sum(c.msgcount for c in conns)
    bar = tqdm(total=total, unit="msg", desc=f"reading {path.name}", leave=False,
               disable=None if progress else True)
    try:
        for n, (conn, bag_ns, data) in enumerate(reader.messages(connections=conns), 1):
            role = role_of[conn.id]
            if role in raw:
                raw[role].append((n, bag_ns, data))
            elif role == "status":
                status.append((n, ts.deserialize_cdr(bytes(data), conn.msgtype)))
            else:
                missions.append((bag_ns, role, ts.deserialize_cdr(bytes(data), conn.msgtype).data))
            if n % 4096 == 0:
                bar.update(4096)
    except BagError:
        raise
    except Exception as exc:  # noqa: BLE001 - any failure inside the reader = bad data
        raise BagError(f"{path}: cannot read messages (truncated or corrupt storage file?): "
                       f"{type(exc).__name__}: {exc}") from None
    finally:
        bar.close()
    stamped = {}
    for role, rows in raw.items():
        msgtype = _ROLES[role].msgtype
        if not rows:
            stamped[role] = Stamped.empty(FLOAT_FIELDS[msgtype])
            continue
        stamps, values = decode_batch([bytes(r[2]) for r in rows], msgtype)
        stamped[role] = Stamped(np.fromiter((r[0] for r in rows), np.int64, len(rows)),
                                np.fromiter((r[1] for r in rows), np.int64, len(rows)),
                                stamps, values)
    document = _latest_document(missions)
    return stamped, status, document


def _latest_document(missions: list[tuple[int, str, str]]) -> str | None:
    """The active mission document (mission/active wins over mission), latest first."""
    for role in ("active", "mission"):
        docs = [d for _, r, d in sorted(missions, key=lambda m: m[0]) if r == role]
        if docs:
            return docs[-1]
    return None


def _match(grid: np.ndarray, stamps: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Index into ``stamps`` of each grid stamp, and whether it matched exactly."""
    if stamps.size == 0:
        return np.zeros(grid.size, int), np.zeros(grid.size, bool)
    order = np.argsort(stamps, kind="stable")
    pos = np.clip(np.searchsorted(stamps[order], grid), 0, stamps.size - 1)
    idx = order[pos]
    return idx, stamps[idx] == grid


def map_velocity(quat: np.ndarray, body: np.ndarray) -> np.ndarray:
    """Body-frame (FLU) velocities (n x 3) rotated into map (ENU) by quaternions (x y z w)."""
    q, w = quat[:, :3], quat[:, 3:4]
    t = 2.0 * np.cross(q, body)
    return body + w * t + np.cross(q, t)


def _odom_state(odom: Stamped, min_speed: float = 1.0) -> np.ndarray:
    """[x, y, z, psi, gamma]: psi = yaw of the pose; gamma = flight-path angle of the twist.

    The twist is the earth-relative velocity (in base_link): its flight-path angle is the
    model's gamma, which the guidance bounds. The pose's pitch is not: on a real airframe
    it includes the angle of attack (JSBSim bags read -pitch as gamma showed false gamma
    violations). Where the twist is (nearly) zero, -pitch is used.
    """
    yaw, pitch, _ = yaw_pitch_roll(odom.values[:, 3:7])
    v = map_velocity(odom.values[:, 3:7], odom.values[:, 7:10])
    horizontal = np.hypot(v[:, 0], v[:, 1])
    gamma = np.where(horizontal >= min_speed, np.arctan2(v[:, 2], horizontal), -pitch)
    return np.column_stack([odom.values[:, :3], yaw, gamma])


def _status_records(status: list, answers: Stamped, origin: int) -> list[StatusRecord]:
    """Status messages on the flight time axis (see the module docstring).

    Each gets its own ``stamp_ns`` key-value, or (without one) the stamp of the last
    ``answers`` message (commands, or odometry) before it in bag order.
    """
    records = []
    for seq, msg in sorted(status, key=lambda s: s[0]):
        values = {kv.key: kv.value for kv in msg.values}
        stamp = _int(values.get("stamp_ns"), 0)
        if stamp <= 0:
            j = int(np.searchsorted(answers.seq, seq)) - 1
            stamp = answers.stamp_ns[max(j, 0)] if answers.seq.size else origin
        records.append(StatusRecord((int(stamp) - origin) / 1e9, int(msg.level), msg.message,
                                    values))
    return records


def _int(value: str | None, default: int = -1) -> int:
    try:
        return int(value)
    except (TypeError, ValueError):
        return default


def _series(name: str, stamped: dict[str, Stamped], records: list[StatusRecord],
            origin: int) -> FlightSeries:
    odom, cmd = stamped["odom"], stamped["cmd"]
    grid = cmd.stamp_ns if cmd.stamp_ns.size else odom.stamp_ns
    k = grid.size
    state = _odom_state(odom)
    idx, _ = _match(grid, odom.stamp_ns)
    # a command answers the odometry with its stamp; without one, use the latest before it
    order = np.argsort(odom.stamp_ns, kind="stable")
    before = order[np.clip(np.searchsorted(odom.stamp_ns[order], grid, side="right") - 1, 0,
                           None)]
    exact = odom.stamp_ns[idx] == grid
    state_rows = state[np.where(exact, idx, before)]
    reference = np.full((k, 5), np.nan)
    ref = stamped["reference"]
    if ref.stamp_ns.size:
        ridx, ok = _match(grid, ref.stamp_ns)
        yaw, pitch, _ = yaw_pitch_roll(ref.values[:, 3:7])
        full = np.column_stack([ref.values[:, :3], yaw, -pitch])
        reference[ok] = full[ridx[ok]]
    err = np.full((k, 3), np.nan)
    if stamped["error"].stamp_ns.size:
        eidx, ok = _match(grid, stamped["error"].stamp_ns)
        err[ok] = stamped["error"].values[eidx[ok]]
    commands = cmd.values if cmd.stamp_ns.size else np.full((k, 3), np.nan)
    t = (grid - origin) / 1e9
    leg = np.full(k, -1)
    waypoint = np.full(k, -1)
    for rec in records:
        rows = t >= rec.t - 1e-12
        leg[rows] = _int(rec.values.get("leg"))
        waypoint[rows] = _int(rec.values.get("waypoint"))
    return FlightSeries(t=t, state=state_rows, reference=reference, bank=-commands[:, 0],
                        gamma_rate=commands[:, 1], h=err[:, 2], point_error=err[:, 0],
                        cross_track=err[:, 1], leg=leg, waypoint=waypoint,
                        events=_events(records), name=name)


def _events(records: list[StatusRecord]) -> list[tuple[float, Event]]:
    """Mission events from the status stream: each status carries at most one, typed."""
    return [(rec.t, event) for rec in records
            if (event := Event.from_fields(rec.values)) is not None]


def _missing_odometry(stamps: np.ndarray) -> int:
    """Odometry messages missing from a regular stream (gaps over 1.5 median periods)."""
    if stamps.size < 3:
        return 0
    steps = np.diff(np.sort(stamps))
    period = float(np.median(steps))
    if period <= 0:
        return 0
    gaps = steps[steps > 1.5 * period]
    return int(np.sum(np.round(gaps / period) - 1))


def recorder_losses(path: str | Path, key: str = LOSS_KEY) -> dict[str, int] | None:
    """Messages per topic the recorder counted as lost (metadata.yaml ``custom_data``).

    ``key``: :data:`LOSS_KEY` (published, never received) or :data:`BEFORE_FIRST_KEY`
    (published before the first message received). None when the bag does not say (a
    single storage file, or not written by our recorder).
    """
    return _counts(*_custom_data(path), key)


def _custom_data(path: str | Path) -> tuple[Path, dict]:
    """The bag's metadata.yaml and its ``custom_data`` ({} without either)."""
    meta = Path(path) / "metadata.yaml"
    if not meta.is_file():
        return meta, {}
    info = yaml.safe_load(meta.read_text(encoding="utf-8")).get("rosbag2_bagfile_information")
    return meta, (info or {}).get("custom_data") or {}


def _counts(meta: Path, custom: dict, key: str) -> dict[str, int] | None:
    """The JSON map of counts under ``key`` in ``custom`` (read from ``meta``), or None."""
    text = custom.get(key)
    if text is None:
        return None
    try:
        return {str(t): int(n) for t, n in json.loads(text).items()}
    except (ValueError, AttributeError, TypeError) as exc:
        raise BagError(f"{meta}: custom_data {key} is not a JSON map of counts: "
                       f"{exc}") from None


def read_bag(path: str | Path, namespace: str | None = None, progress: bool = True,
             name: str | None = None) -> RecordedFlight:
    """Read one vehicle's flight from a bag (see the module docstring).

    Raises :class:`BagError` with a one-line message for anything that is not a readable
    bag of this project (not a bag, missing odometry, wrong types, corrupt storage).
    """
    path = Path(path)
    if not path.exists():
        raise BagError(f"{path}: no such file or directory")
    if not _is_bag(path):
        raise BagError(f"{path}: not a rosbag2 bag (expected a directory with metadata.yaml, "
                       "or a .mcap/.db3 file)")
    try:
        reader = AnyReader([path], default_typestore=jazzy_typestore())
        reader.open()
    except Exception as exc:  # noqa: BLE001 - rosbags raises several types for bad bags
        raise BagError(f"{path}: cannot open the bag: {_broken_file(path) or exc}") from None
    try:
        ns = _pick_namespace(reader, path, namespace)
        roles = _connections(reader, path, ns)
        counts = {c.topic: c.msgcount for c in reader.connections}
        stamped, status, document = _read_messages(reader, path, roles, progress)
    finally:
        reader.close()
    odom = stamped["odom"]
    if odom.stamp_ns.size == 0:
        raise BagError(f"{path}: the odometry topic {interfaces.ODOM.resolved(ns)} has no "
                       "messages")
    grid = stamped["cmd"].stamp_ns if stamped["cmd"].stamp_ns.size else odom.stamp_ns
    origin = int(grid.min())
    records = _status_records(status, stamped["cmd"] if stamped["cmd"].seq.size else odom,
                              origin)
    label = name or path.name
    flight = RecordedFlight(
        name=label, path=path, namespace=ns, series=_series(label, stamped, records, origin),
        odom_t=(odom.stamp_ns - origin) / 1e9, odom_state=_odom_state(odom), status=records,
        mission_document=document, topic_counts=counts, time_origin_ns=origin)
    meta, custom = _custom_data(path)   # metadata.yaml read once for both counts
    flight.recorder_lost = _counts(meta, custom, LOSS_KEY)
    flight.recorder_before_first = _counts(meta, custom, BEFORE_FIRST_KEY)
    lost = {t: n for t, n in (flight.recorder_lost or {}).items() if n}
    if lost:
        flight.warnings.append(
            f"the recorder lost {sum(lost.values())} messages (published, never received): "
            + ", ".join(f"{t} {n}" for t, n in sorted(lost.items())))
    missing = _missing_odometry(odom.stamp_ns)
    if missing:
        flight.warnings.append(
            f"{missing} odometry messages missing (gaps in the stamps): the recorder did not "
            "receive everything that was published")
    for role in ("cmd", "error"):
        if stamped[role].stamp_ns.size == 0:
            flight.warnings.append(f"no {_ROLES[role].resolved(ns)} messages: "
                                   "the metrics that need them are undefined")
    return flight
