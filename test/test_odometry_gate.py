"""The odometry gate against the takeover attacks of issue 16 (ROS-free, exact counts).

Each attack interleaves a forged stream with a real one flown by the kinematic plant at
50 Hz (80 deg bank turns, measurement noise), as a second DDS publisher would. The gate must
accept every real sample and none of the forged ones; a genuine clock reset (a restarted
plant) must be taken within a few samples once the old stream is silent.
"""

import math
from collections import deque

import numpy as np
import pytest

from liepc_guidance.core.odometry_gate import (
    GateParams,
    OdometryGate,
    Rejection,
    Sample,
)
from liepc_guidance.core.types import AircraftState, as_floats
from sim_node.plant import Plant, PlantParams

DT_NS = 20_000_000
REAL, FORGER = "01" * 8, "ff" * 8


def real_flight(seconds: float, noise: float = 1.0, t0_ns: int = 10**9):
    """(stamp, state) of the plant flying alternating 80 deg bank turns, 50 Hz."""
    plant = Plant(PlantParams(noise_position=noise, noise_angle=0.01 if noise else 0.0),
                  np.array([0.0, 0.0, 500.0, 0.0, 0.0]))
    out = []
    for k in range(round(seconds * 50)):
        bank = math.radians(80.0) * (1 if (k // 250) % 2 == 0 else -1)
        plant.step(0.02, bank, math.radians(2.0) * math.sin(k / 40))
        state = AircraftState(plant.measure(), plant.ground_velocity())
        out.append((t0_ns + (k + 1) * DT_NS, state))
    return out


def shifted(state: AircraftState, dx: float = 0.0, dy: float = 0.0, velocity=None):
    full = state.full.copy()
    full[0] += dx
    full[1] += dy
    return AircraftState(full, state.ground_velocity if velocity is None else velocity)


def run_attack(forge, rate_factor: int = 1, seconds: float = 6.0, **params):
    """Interleave ``rate_factor`` forged samples after each real one; count the outcomes."""
    gate = OdometryGate(GateParams(**params))
    real_ok = forged_ok = 0
    reasons: dict[Rejection, int] = {}
    wall = 0.0
    for i, (stamp, state) in enumerate(real_flight(seconds)):
        wall += 0.02
        real_ok += gate.check(Sample(stamp, state, wall, REAL)).accepted
        for j in range(rate_factor):
            stamp_f, state_f = forge(i, j, stamp, state)
            v = gate.check(Sample(stamp_f, state_f, wall + 1e-4 * (j + 1), FORGER))
            forged_ok += v.accepted
            if not v.accepted:
                reasons[v.rejection] = reasons.get(v.rejection, 0) + 1
    return real_ok, forged_ok, reasons


N_REAL = 300  # 6 s at 50 Hz


def node_running(gate: OdometryGate, start: float, end: float) -> None:
    """The node's 10 Hz stale timer between ``start`` and ``end`` (wall s): it is running."""
    for k in range(round((end - start) / 0.1) + 1):
        gate.observe(min(end, start + 0.1 * k))


def test_every_real_sample_of_a_noisy_hard_turning_flight_is_accepted():
    gate = OdometryGate(GateParams())
    verdicts = [gate.check(Sample(t, s, k * 0.02, REAL)) for k, (t, s) in
                enumerate(real_flight(30.0))]
    assert all(v.accepted for v in verdicts), [v.detail for v in verdicts if not v.accepted][:3]


ATTACKS = {
    # name: (forge(i, j, real_stamp, real_state), forged samples per real one)
    "ahead_0.9s_50Hz": (lambda i, j, t, s: (t + 900_000_000, shifted(s, dy=150.0)), 1),
    "behind_2s_clock_reset_50Hz": (lambda i, j, t, s: (t - 2 * 10**9, shifted(s, dy=300.0)), 1),
    "20km_away_1kHz": (lambda i, j, t, s: (t + (j + 1) * 1_000_000, shifted(s, dx=20_000.0)),
                       20),
    "real_plus_300m_1kHz": (lambda i, j, t, s: (t + (j + 1) * 1_000_000, shifted(s, dy=300.0)),
                            20),
    "real_plus_300m_50Hz_newer_stamps": (lambda i, j, t, s: (t + 10_000_000,
                                                             shifted(s, dy=300.0)), 1),
    "behind_2s_consistent_1kHz": (lambda i, j, t, s: (t - 2 * 10**9 + j * 1_000_000,
                                                      shifted(s, dy=30.0)), 20),
    "velocity_lie_fast": (lambda i, j, t, s: (t + 10_000_000,
                                              shifted(s, velocity=np.array([0.0, 400.0, 0.0]))),
                          1),
    "velocity_lie_turn": (lambda i, j, t, s: (t + 10_000_000, shifted(
        s, velocity=s.ground_velocity + np.array([0.0, 100.0, 0.0]))), 1),
}


@pytest.mark.parametrize("name", list(ATTACKS))
def test_takeover_attacks_never_get_a_sample_in(name):
    forge, rate = ATTACKS[name]
    real_ok, forged_ok, reasons = run_attack(forge, rate)
    print(f"{name}: real accepted {real_ok}/{N_REAL}, forged accepted {forged_ok}, {reasons}")
    assert forged_ok == 0
    assert real_ok == N_REAL


def test_an_occasional_forged_sample_close_to_the_real_one_gets_in_but_cannot_drag():
    """Residual risk (documented): a forger within the noise margin is indistinguishable."""
    real_ok, forged_ok, _ = run_attack(lambda i, j, t, s: (t + 10_000_000, shifted(s, dy=4.0)))
    assert forged_ok > 0 and real_ok == N_REAL  # both accepted: the real one is never displaced


def test_a_20km_jump_in_1ms_is_refused():
    gate = OdometryGate(GateParams())
    s = AircraftState(np.array([0.0, 0.0, 500.0, 0.0, 0.0]))
    assert gate.check(Sample(10**9, s, 0.0)).accepted
    v = gate.check(Sample(10**9 + 1_000_000, shifted(s, dx=20_000.0), 0.001))
    assert v.rejection is Rejection.POSITION_JUMP and "20000" in v.detail


def test_a_heading_flip_and_a_gamma_jump_are_refused():
    gate = OdometryGate(GateParams())
    s = AircraftState(np.array([0.0, 0.0, 500.0, 0.0, 0.0]))
    gate.check(Sample(10**9, s, 0.0))
    flip = AircraftState(np.array([3.0, 0.0, 500.0, math.pi / 2, 0.0]))
    assert gate.check(Sample(10**9 + DT_NS, flip, 0.02)).rejection is Rejection.TURN_RATE
    dive = AircraftState(np.array([3.0, 0.0, 500.0, 0.0, -0.5]))
    assert gate.check(Sample(10**9 + DT_NS, dive, 0.02)).rejection is Rejection.CLIMB_RATE


def test_a_restarted_plant_is_a_new_time_base_once_the_old_stream_is_silent():
    gate = OdometryGate(GateParams())
    flight = real_flight(2.0, noise=0.0, t0_ns=30 * 10**9)
    for k, (t, s) in enumerate(flight):
        assert gate.check(Sample(t, s, k * 0.02)).accepted
    wall = len(flight) * 0.02 + 0.6          # 0.6 s of silence (quiet = 0.5 s)
    node_running(gate, (len(flight) - 1) * 0.02, wall)
    restarted = real_flight(1.0, noise=0.0, t0_ns=0)   # clock from 0, back at the origin
    verdicts = [gate.check(Sample(t, shifted(s, dx=5000.0), wall + k * 0.02))
                for k, (t, s) in enumerate(restarted)]
    first = next(k for k, v in enumerate(verdicts) if v.accepted)
    assert first == GateParams().confirmations - 1 and verdicts[first].new_base
    assert all(v.accepted for v in verdicts[first:])
    assert all(v.rejection is Rejection.TIME_JUMP for v in verdicts[:first])


def test_a_new_time_base_is_refused_while_the_old_stream_is_alive():
    gate = OdometryGate(GateParams())
    for k, (t, s) in enumerate(real_flight(1.0, noise=0.0, t0_ns=30 * 10**9)):
        gate.check(Sample(t, s, k * 0.02))
    wall = 50 * 0.02 + 0.1                   # only 0.1 s of silence
    verdicts = [gate.check(Sample(t, s, wall + k * 0.001)) for k, (t, s) in
                enumerate(real_flight(0.2, noise=0.0, t0_ns=0))]
    assert not any(v.accepted for v in verdicts)


def test_a_lockstep_plant_re_offering_its_initial_state_is_taken():
    gate = OdometryGate(GateParams())
    s = AircraftState(np.array([0.0, 0.0, 500.0, 0.0, 0.0]))
    gate.check(Sample(40 * 10**9, shifted(s, dx=6000.0), 0.0))
    node_running(gate, 0.0, 1.0)
    offers = [gate.check(Sample(0, s, 1.0 + 0.5 * k)) for k in range(3)]
    assert [v.accepted for v in offers] == [False, False, True] and offers[2].new_base


def test_a_clock_reset_the_sim_clock_agrees_with_is_taken_at_once():
    gate = OdometryGate(GateParams())
    s = AircraftState(np.array([0.0, 0.0, 500.0, 0.0, 0.0]))
    gate.check(Sample(40 * 10**9, s, 0.0), clock_ns=40 * 10**9)
    v = gate.check(Sample(DT_NS, shifted(s, dx=6000.0), 0.02), clock_ns=DT_NS)
    assert v.accepted and v.new_base


def test_stamps_ahead_of_the_sim_clock_are_refused():
    gate = OdometryGate(GateParams())
    s = AircraftState(np.array([0.0, 0.0, 500.0, 0.0, 0.0]))
    assert gate.check(Sample(10**9, s, 0.0), clock_ns=10**9).accepted
    v = gate.check(Sample(10**9 + 900_000_000, s, 0.02), clock_ns=10**9 + DT_NS)
    assert v.rejection is Rejection.FUTURE_STAMP


def test_pinning_the_first_publisher_refuses_even_plausible_samples_of_another():
    gate = OdometryGate(GateParams(pin="first"))
    flight = real_flight(1.0, noise=0.0)
    for k, (t, s) in enumerate(flight):
        assert gate.check(Sample(t, s, k * 0.02, REAL)).accepted
        v = gate.check(Sample(t + 1_000_000, s, k * 0.02 + 1e-3, FORGER))
        assert v.rejection is Rejection.PUBLISHER
    # The pinned publisher went silent (a restarted plant has a new GID): re-pinned.
    wall = 1.0 + 0.6
    node_running(gate, 0.98, wall)
    later = real_flight(0.2, noise=0.0, t0_ns=flight[-1][0] + DT_NS)
    verdicts = [gate.check(Sample(t, s, wall + k * 0.02, FORGER)) for k, (t, s) in
                enumerate(later)]
    assert [v.accepted for v in verdicts[:3]] == [False, False, True]
    assert gate.pinned == FORGER


def test_a_configured_publisher_is_final():
    gate = OdometryGate(GateParams(pin=REAL))
    s = AircraftState(np.array([0.0, 0.0, 500.0, 0.0, 0.0]))
    for k in range(10):
        assert gate.check(Sample(k * DT_NS, s, 10.0 * k, FORGER)).rejection is Rejection.PUBLISHER
    assert gate.check(Sample(DT_NS, s, 100.0, REAL)).accepted


@pytest.mark.parametrize("bad", [dict(speed=0.0), dict(max_step=math.inf), dict(quiet=-1.0),
                                 dict(bank_max=2.0), dict(confirmations=0)])
def test_bad_gate_parameters_are_refused(bad):
    with pytest.raises(ValueError, match="odometry gate"):
        GateParams(**bad)


# -- a stalled node (issue 16: 62 forged samples of far_20km_1kHz got in on a loaded machine) ----


def stalled_node(forge, rate: int, stalls, seconds: float = 6.0, depth: int = 50, **params):
    """The gate in a node whose process stalls, fed through a keep-last DDS queue.

    The real plant sends at 50 Hz, the forger ``rate`` samples after each real one (1 ms
    apart); both go into the node's queue of ``depth`` samples (the oldest dropped when
    full, as DDS keep-last does). While the node runs (every ms outside ``stalls``, a list
    of (start, end) wall s) it checks everything queued, and its stale timer observes at
    10 Hz; while stalled it does nothing. Returns (real samples checked, real accepted,
    forged accepted).
    """
    gate = OdometryGate(GateParams(**params))
    sent = []   # (send wall, stamp, state, forged)
    for i, (stamp, state) in enumerate(real_flight(seconds)):
        wall = (i + 1) * 0.02
        sent.append((wall, stamp, state, False))
        for j in range(rate):
            stamp_f, state_f = forge(i, j, stamp, state)
            sent.append((wall + 1e-3 * (j + 1), stamp_f, state_f, True))
    sent.sort(key=lambda e: e[0])
    queue: deque = deque(maxlen=depth)
    real_checked = real_ok = forged_ok = 0
    k = 0
    for ms in range(1, round(seconds * 1000) + 200):
        now = ms * 1e-3
        while k < len(sent) and sent[k][0] <= now - 5e-4:   # 0.5 ms of delivery
            queue.append(sent[k])
            k += 1
        if any(a <= now < b for a, b in stalls):
            continue
        if ms % 100 == 0:
            gate.observe(now)
        wall = now
        while queue:
            _, stamp, state, is_forged = queue.popleft()
            wall += 2e-5                                   # 20 us per sample
            verdict = gate.check(Sample(stamp, state, wall, ""))   # no publisher GID (rclpy)
            if is_forged:
                forged_ok += verdict.accepted
            else:
                real_checked += 1
                real_ok += verdict.accepted
    return real_checked, real_ok, forged_ok


STALLS = [(1.0, 1.6), (2.0, 3.2), (3.5, 4.1), (4.12, 4.7), (4.72, 5.3)]
"""Stalls of 0.6-1.2 s, the last three back to back with 20 ms of running between."""


@pytest.mark.parametrize("name", ["20km_away_1kHz", "real_plus_300m_1kHz", "ahead_0.9s_50Hz",
                                  "behind_2s_consistent_1kHz"])
def test_a_stalled_node_keeps_the_real_stream_and_refuses_the_forger(name):
    forge, rate = ATTACKS[name]
    checked, real_ok, forged_ok = stalled_node(forge, min(rate, 19), STALLS)  # 19: no stamp
    # of the forger's equal to the next real one's
    print(f"{name} with stalls: {real_ok}/{checked} real accepted, {forged_ok} forged")
    assert forged_ok == 0
    assert real_ok == checked > 100      # every real sample that reached it, after each stall


def test_the_stall_simulation_reproduces_the_incident_with_wall_silence():
    """Control: silence taken from the wall clock alone (the old rule) lets the forger in."""
    forge, rate = ATTACKS["20km_away_1kHz"]
    _, _, forged_ok = stalled_node(forge, min(rate, 19), STALLS, observed_gap=1e9)
    assert forged_ok > 0


def test_samples_lost_in_a_stall_are_not_a_new_time_base_unless_the_stamps_run_ahead():
    gate = OdometryGate(GateParams())
    flight = real_flight(3.0, noise=0.0)
    for k, (t, s) in enumerate(flight[:50]):
        assert gate.check(Sample(t, s, 0.02 * (k + 1) + 1e-3)).accepted
    t, s = flight[99]                        # 1 s of samples lost, received 1 s later
    later = gate.check(Sample(t, s, 0.02 * 100 + 1e-3))
    assert later.accepted and not later.new_base and gate.lead(Sample(t, s, 2.001)) <= 0.0
    t, s = flight[149]                       # stamped 0.9 s ahead of the stream's clock
    assert gate.check(Sample(t, s, 0.02 * 105 + 1e-3)).rejection is Rejection.TIME_JUMP


def test_state_vectors_become_the_same_python_floats_whatever_their_container():
    # as_floats (the gate's, the filter's and the wind estimate's conversion): the floats
    # of float(v[i]) exactly, Python floats, for the state's float64 arrays and for any
    # other array or sequence (float32 values, integers, a tuple).
    rng = np.random.default_rng(4)
    vectors = [rng.normal(size=5) * 1e3, rng.normal(size=3).astype(np.float32),
               np.arange(5), [1, 2, 3.5], (0.1, -0.0, 7e300, 2.0)]
    for v in vectors:
        for n in (2, 3):
            out = as_floats(v, n)
            assert out == [float(x) for x in v[:n]]
            assert all(type(x) is float for x in out)
    assert math.copysign(1.0, as_floats(np.array([-0.0]), 1)[0]) == -1.0
