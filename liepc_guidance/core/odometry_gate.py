"""Odometry integrity gate: which odometry samples the guidance may believe (issue 16).

Anyone on the DDS domain can publish on ``odom``. Without DDS-Security (docs/RELIABILITY.md,
"Authentication") the guidance cannot know who sent a sample, but it can refuse samples
that a real aircraft cannot produce, and refuse to let a second stream displace the one it
is following:

* **Plausibility** against the last accepted sample, ``dt`` seconds earlier by the stamps:
  position within ``(max_speed) dt + position_margin``; heading change within the turn rate
  the bank limit allows (``g tan(bank_max) / V``, times ``turn_factor``) plus
  ``angle_margin``; gamma change within ``gamma_rate_max dt + angle_margin``; the reported
  ground speed below the largest plausible one, its change within the turn's acceleration
  plus ``velocity_tolerance``, and the position change agrees with it (trapezoid) within
  ``velocity_tolerance dt + position_margin``.
* **Time**: a stamp equal to the last is a duplicate; a little behind (up to
  ``reset_threshold``) is out of order; a stamp ahead of the node's own clock by more than
  ``max_future`` (only when the node's clock is the simulation clock) is refused.
* **A new time base** (a stamp far behind, or more than ``max_step`` ahead) or an
  implausible jump is never taken from one sample. It is taken when the clock source agrees
  (the node's ``/clock`` went back with it), or when ``confirmations`` consecutive samples
  of one publisher agree with each other (a re-offer of the same sample counts, as a
  lockstep plant waiting for its first answer repeats it) **and** the followed stream has
  been silent (or refused) for ``quiet`` seconds. A second publisher interleaving its stream
  with the real one therefore never wins, however fast or consistent it is; a restarted plant (new
  clock from 0, new position) is taken once the old stream is gone.
* **Silence is observed, not assumed** (a stalled machine once let a forged stream in):
  the quiet time counts only wall time the node was seen running, by the samples it
  checked and by :meth:`OdometryGate.observe` (the node's 10 Hz stale timer); each
  interval counts at most ``observed_gap``. A process stalled for seconds has observed
  nothing in them: after the stall its queue holds mostly the 1 kHz forger's samples, and
  they are not taken until the real stream has been absent ``quiet`` s of running time.
* **A gap is not a new time base**: a sample more than ``max_step`` after the last
  accepted one (the samples between lost while the node stalled) is still the followed
  stream when its stamp is at most ``max_lead`` ahead of that stream's clock as the node
  has seen it (the wall time minus the smallest latency of its last 0.5-1 s: stamps that
  run at the wall clock's rate) and the kinematics agree; a forger stamping ahead is not.
* **Publisher pinning** (optional): ``pin="first"`` follows only the publisher of the
  first accepted sample (re-pinned after a new time base is taken), or ``pin=<gid hex>``
  only that one.

The gate is pure bookkeeping: the node feeds it (stamp, state, wall time, publisher id,
node clock) and counts the returned :class:`Rejection`.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from liepc_guidance.core.references import wrap_angle
from liepc_guidance.core.types import AircraftState

GRAVITY = 9.80665


class Rejection(enum.Enum):
    """Why a sample was refused; the value is the counter suffix ``odom_dropped_<value>``."""

    DUPLICATE = "duplicate"
    OUT_OF_ORDER = "out_of_order"
    FUTURE_STAMP = "future_stamp"
    TIME_JUMP = "time_jump"
    POSITION_JUMP = "position_jump"
    TURN_RATE = "turn_rate"
    CLIMB_RATE = "climb_rate"
    VELOCITY_MISMATCH = "velocity_mismatch"
    PUBLISHER = "publisher"


@dataclass(frozen=True)
class GateParams:
    """Limits of the gate (SI units; the node maps its ``odom_*`` parameters onto them).

    Attributes:
        speed: airspeed V of the aircraft, m/s.
        bank_max: bank limit, rad (sets the largest plausible turn rate).
        gamma_rate_max: flight-path-angle rate limit, rad/s.
        max_wind: wind added to the largest ground speed, m/s.
        speed_factor: the largest plausible airspeed as a multiple of ``speed``.
        turn_factor: the largest plausible turn rate as a multiple of g tan(bank_max) / V.
        position_margin: measurement noise allowance on positions, m.
        angle_margin: measurement noise allowance on psi and gamma, rad.
        velocity_tolerance: noise allowance on the reported velocity, m/s (its change
            between samples, and its disagreement with the position change); the reported
            ground speed must stay below ``speed * speed_factor + max_wind``.
        reset_threshold: a stamp further behind than this is a new time base, s.
        max_step: a stamp further ahead than this is a new time base, s.
        max_future: allowed lead of a stamp over the node's clock, s (only checked when
            the node's clock is the simulation clock).
        confirmations: consecutive agreeing samples that make a new time base.
        quiet: the followed stream must have been silent this long (wall s, observed)
            before a new time base is taken without the clock's agreement.
        observed_gap: an interval between two observations of the node running (samples,
            :meth:`OdometryGate.observe`) counts at most this much silence, s.
        max_lead: a sample after a gap beyond ``max_step`` continues the followed stream
            if its stamp leads that stream's observed clock by at most this much, s.
        pin: "" (any publisher), "first", or the publisher GID as hex.
        plausibility: check the kinematics (off: only the time and publisher rules, for
            tests that teleport the aircraft on purpose).
    """

    speed: float = 150.0
    bank_max: float = math.radians(80.0)
    gamma_rate_max: float = math.radians(30.0)
    max_wind: float = 50.0
    speed_factor: float = 1.5
    turn_factor: float = 2.0
    position_margin: float = 10.0
    angle_margin: float = math.radians(10.0)
    velocity_tolerance: float = 20.0
    reset_threshold: float = 1.0
    max_step: float = 0.5
    max_future: float = 0.2
    confirmations: int = 3
    quiet: float = 0.5
    observed_gap: float = 0.15
    max_lead: float = 0.2
    pin: str = ""
    plausibility: bool = True

    def __post_init__(self) -> None:
        """Reject limits that would make the gate meaningless."""
        for name in ("speed", "max_step", "reset_threshold", "speed_factor", "turn_factor",
                     "observed_gap"):
            if not (math.isfinite(getattr(self, name)) and getattr(self, name) > 0):
                raise ValueError(f"odometry gate: {name} must be positive and finite")
        for name in ("max_wind", "position_margin", "angle_margin", "velocity_tolerance",
                     "max_future", "quiet", "max_lead"):
            if not (math.isfinite(getattr(self, name)) and getattr(self, name) >= 0):
                raise ValueError(f"odometry gate: {name} must be >= 0 and finite")
        if not 0.0 < self.bank_max < math.pi / 2:
            raise ValueError("odometry gate: bank_max must be in (0, pi/2)")
        if self.confirmations < 1:
            raise ValueError("odometry gate: confirmations must be >= 1")


class Sample(NamedTuple):
    """One odometry sample as the gate sees it (a named tuple: one per odometry message)."""

    stamp_ns: int
    state: AircraftState
    wall: float
    publisher: str = ""


@dataclass(frozen=True)
class Verdict:
    """The gate's answer: accepted (``rejection is None``) or why not.

    ``new_base`` is True when the sample starts a new time base (a clock reset or a
    re-acquired stream): the node restarts the current leg's timing.
    """

    rejection: Rejection | None
    detail: str = ""
    new_base: bool = False

    @property
    def accepted(self) -> bool:
        """True if the sample may be used."""
        return self.rejection is None


_ACCEPTED = Verdict(None)
"""The verdict of an accepted sample on the same time base (one object for all of them)."""
OFFSET_WINDOW = 0.5
"""Wall seconds per bucket of the stream-clock estimate (two buckets: its last 0.5-1 s)."""


class OdometryGate:
    """Stateful plausibility gate over an odometry stream (see the module docstring)."""

    def __init__(self, params: GateParams) -> None:
        """Empty gate: the first sample is accepted (and pins its publisher with ``first``)."""
        self.params = params
        self.last: Sample | None = None
        self.pinned = "" if params.pin in ("", "first") else params.pin.lower()
        self._chains: dict[str, list[Sample]] = {}
        # Limits derived once (GateParams is frozen): every sample uses them.
        self.accel_max = params.turn_factor * GRAVITY * math.tan(params.bank_max)
        """Largest plausible change of the ground velocity, m/s^2 (the turn's, times the factor)."""
        self.turn_rate_max = self.accel_max / params.speed
        """Largest plausible heading rate, rad/s."""
        self._reach_speed = params.speed * params.speed_factor + params.max_wind
        self.silence = 0.0
        """Observed wall seconds since the last accepted sample (see the module)."""
        self._seen: float | None = None
        # Smallest (wall - stamp) of accepted samples, in two buckets of OFFSET_WINDOW s.
        self._offsets = [math.inf, math.inf]
        self._bucket_wall = -math.inf

    def observe(self, wall: float) -> None:
        """The node is running at ``wall`` (s): silence since the last observation counts.

        Called for every checked sample and by the node's timer; an interval longer than
        ``observed_gap`` (the process was stalled, it observed nothing) counts that much.
        """
        seen = self._seen
        if seen is None or wall > seen:
            if seen is not None:
                self.silence += min(wall - seen, self.params.observed_gap)
            self._seen = wall

    def check(self, sample: Sample, clock_ns: int | None = None) -> Verdict:
        """Accept or refuse ``sample``; ``clock_ns`` is the node's sim clock (None = wall).

        Accepted samples become the reference for the next ones.
        """
        p = self.params
        self.observe(sample.wall)
        if self.pinned and sample.publisher.lower() != self.pinned:
            refusal = Verdict(Rejection.PUBLISHER, f"publisher {sample.publisher[:16]} is not "
                              f"the pinned {self.pinned[:16]}")
            # Pinned to the first publisher: a restarted one (new GID) is taken like a new
            # time base, once the pinned stream is silent. A configured GID is final.
            return self._candidate(sample, refusal) if p.pin == "first" else refusal
        if clock_ns is not None and sample.stamp_ns > clock_ns + p.max_future * 1e9:
            lead = (sample.stamp_ns - clock_ns) * 1e-9
            return Verdict(Rejection.FUTURE_STAMP, f"stamp {lead:.3f} s ahead of the node's clock")
        last = self.last
        if last is None:
            return self._take(sample, new_base=False)
        step = (sample.stamp_ns - last.stamp_ns) * 1e-9
        if step == 0.0:
            return Verdict(Rejection.DUPLICATE, "duplicate stamp")
        if -p.reset_threshold <= step < 0.0:
            return Verdict(Rejection.OUT_OF_ORDER, f"stamp {-step:.3f} s behind the last")
        # Beyond max_step: samples lost in a stall if the stream's own clock agrees.
        if step < 0.0 or (step > p.max_step and self.lead(sample) > p.max_lead):
            if (step < 0.0 and clock_ns is not None
                    and clock_ns < last.stamp_ns - p.reset_threshold * 1e9):
                return self._take(sample, new_base=True)  # the clock source went back too
            return self._candidate(sample, Verdict(
                Rejection.TIME_JUMP, f"stamp jumped {step:+.3f} s: a new time base needs "
                f"{p.confirmations} agreeing samples after {p.quiet} s without the old stream"))
        why = self.implausible(last, sample) if p.plausibility else None
        if why is not None:
            return self._candidate(sample, why)
        return self._take(sample, new_base=False)

    def implausible(self, a: Sample, b: Sample) -> Verdict | None:
        """Why ``b`` cannot follow ``a`` (stamps increasing), or None.

        Plain floats, not numpy: this runs for every odometry message (1 kHz bursts).
        """
        p = self.params
        dt = (b.stamp_ns - a.stamp_ns) * 1e-9
        pa, pb = a.state.values(), b.state.values()
        dx, dy, dz = pb[0] - pa[0], pb[1] - pa[1], pb[2] - pa[2]
        jump = math.sqrt(dx * dx + dy * dy + dz * dz)
        reach = self._reach_speed * dt + p.position_margin
        if not jump <= reach:
            return Verdict(Rejection.POSITION_JUMP,
                           f"moved {jump:.1f} m in {dt:.3f} s (at most {reach:.1f} m)")
        dpsi = abs(wrap_angle(pb[3] - pa[3]))
        if dpsi > self.turn_rate_max * dt + p.angle_margin:
            return Verdict(Rejection.TURN_RATE, f"heading changed {math.degrees(dpsi):.1f} deg "
                           f"in {dt:.3f} s")
        if len(pa) > 4 and len(pb) > 4:
            dgamma = abs(pb[4] - pa[4])
            if dgamma > p.gamma_rate_max * dt + p.angle_margin:
                return Verdict(Rejection.CLIMB_RATE, f"gamma changed "
                               f"{math.degrees(dgamma):.1f} deg in {dt:.3f} s")
        va, vb = a.state.velocity_values(), b.state.velocity_values()
        if va is None or vb is None:
            return None
        return self._velocity_check(va, vb,
                                    (dx, dy, dz), dt)

    def _velocity_check(self, va, vb, moved: tuple[float, float, float],
                        dt: float) -> Verdict | None:
        p = self.params
        ax, ay, az = va
        bx, by, bz = vb
        top = self._reach_speed
        speed = math.sqrt(bx * bx + by * by + bz * bz)
        if speed > top:
            return Verdict(Rejection.VELOCITY_MISMATCH,
                           f"ground speed {speed:.1f} m/s above {top:.1f} m/s")
        accel = math.sqrt((bx - ax) ** 2 + (by - ay) ** 2 + (bz - az) ** 2)
        if accel > self.accel_max * dt + p.velocity_tolerance:
            return Verdict(Rejection.VELOCITY_MISMATCH,
                           f"velocity changed {accel:.1f} m/s in {dt:.3f} s")
        h = 0.5 * dt
        miss = math.sqrt((moved[0] - h * (ax + bx)) ** 2 + (moved[1] - h * (ay + by)) ** 2
                         + (moved[2] - h * (az + bz)) ** 2)
        if miss > p.velocity_tolerance * dt + p.position_margin:
            return Verdict(Rejection.VELOCITY_MISMATCH, f"position change disagrees with "
                           f"the reported velocity by {miss:.1f} m over {dt:.3f} s")
        return None

    def lead(self, sample: Sample) -> float:
        """How far ``sample``'s stamp is ahead of the followed stream's clock, s.

        That clock is the wall time minus the smallest latency (wall - stamp) of the
        accepted samples of the last 0.5-1 s (inf before any).
        """
        return sample.stamp_ns * 1e-9 - sample.wall + min(self._offsets)

    # -- internals ----------------------------------------------------------------------------
    def _take(self, sample: Sample, new_base: bool) -> Verdict:
        self.last = sample
        self.silence = 0.0
        offset = sample.wall - sample.stamp_ns * 1e-9
        if new_base:
            self._offsets = [offset, offset]
            self._bucket_wall = sample.wall
        elif sample.wall - self._bucket_wall >= OFFSET_WINDOW:
            self._offsets = [self._offsets[1], offset]
            self._bucket_wall = sample.wall
        elif offset < self._offsets[1]:
            self._offsets[1] = offset
        if self._chains:
            self._chains.clear()
        if self.params.pin == "first" and (new_base or not self.pinned):
            self.pinned = sample.publisher.lower()
        return Verdict(None, "new time base", True) if new_base else _ACCEPTED

    def _candidate(self, sample: Sample, refusal: Verdict) -> Verdict:
        """Extend (or restart) the chain of samples proposing a new time base."""
        # One chain per publisher: a second stream interleaved with a re-appearing real
        # one must not keep breaking the real one's chain.
        chain = self._chains.setdefault(sample.publisher, [])
        if len(self._chains) > 16:  # a flood of fake publisher ids: keep this one only
            self._chains = {sample.publisher: chain}
        prev = chain[-1] if chain else None
        agrees = prev is not None and (
            (sample.stamp_ns == prev.stamp_ns
             and np.array_equal(sample.state.full, prev.state.full))
            or (0 < (sample.stamp_ns - prev.stamp_ns) * 1e-9 <= self.params.max_step
                and self.implausible(prev, sample) is None))
        if agrees:
            chain.append(sample)
        else:
            chain[:] = [sample]
        if len(chain) >= self.params.confirmations and self.silence >= self.params.quiet:
            return self._take(sample, new_base=True)
        return refusal
