"""The ROS-free half of the MAVLink bridge (core/autopilot.py): frames, signs, setpoints, link."""

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from liepc_guidance.core import autopilot as ap
from liepc_guidance.ros.conversions import quaternion_from_euler, rotation_matrix

angles = st.floats(-math.pi + 1e-3, math.pi - 1e-3)


@given(roll=st.floats(-1.4, 1.4), pitch=st.floats(-1.4, 1.4), yaw=angles)
def test_quaternion_round_trip_and_matches_the_ros_helper(roll, pitch, yaw):
    w, x, y, z = ap.quaternion_wxyz(roll, pitch, yaw)
    assert ap.euler_from_wxyz(w, x, y, z) == pytest.approx((roll, pitch, yaw), abs=1e-9)
    assert (x, y, z, w) == pytest.approx(quaternion_from_euler(roll, pitch, yaw), abs=1e-12)


def _frd_in_ned(roll, pitch, yaw):
    """Body FRD axes in NED (columns), from the same Z-Y-X rotation."""
    return rotation_matrix(roll, pitch, yaw)


@given(bank=st.floats(-1.2, 1.2), gamma=st.floats(-0.4, 0.4), psi=angles)
def test_flu_enu_attitude_and_frd_ned_attitude_are_the_same_body(bank, gamma, psi):
    """ROS (ENU/FLU) and MAVLink (NED/FRD) Euler angles describe one physical attitude.

    ROS: roll = bank, pitch = -gamma, yaw = psi; MAVLink: roll = bank, pitch = gamma,
    yaw = pi/2 - psi. Axis by axis the body vectors agree.
    """
    flu_in_enu = rotation_matrix(bank, -gamma, psi)
    frd_in_ned = _frd_in_ned(bank, gamma, ap.yaw_ned_from_enu(psi))
    enu_from_ned = np.array([[0, 1, 0], [1, 0, 0], [0, 0, -1]])
    flu_from_frd = np.diag([1, -1, -1])
    np.testing.assert_allclose(enu_from_ned @ frd_in_ned, flu_in_enu @ flu_from_frd, atol=1e-12)


def test_frames_by_example():
    assert ap.ned_to_enu(10.0, 5.0, -1.0) == (5.0, 10.0, 1.0)
    assert ap.enu_to_ned(5.0, 10.0, 1.0) == (10.0, 5.0, -1.0)
    assert ap.yaw_enu_from_ned(0.0) == pytest.approx(math.pi / 2)   # north
    assert ap.yaw_enu_from_ned(math.pi / 2) == pytest.approx(0.0)   # east
    # a right turn (clockwise seen from above) is a positive bank in both conventions:
    # the FRD body y (right wing) points down when roll > 0
    right_wing_ned = _frd_in_ned(0.3, 0.0, 0.0)[:, 1]
    assert right_wing_ned[2] > 0


def test_setpoint_roll_pitch_thrust_and_the_gamma_integrator():
    p = ap.SetpointParams(trim_pitch=math.radians(3), gamma_max=math.radians(10),
                          thrust_mode="airspeed", airspeed=20.0, trim_thrust=0.5,
                          thrust_per_airspeed=0.05, thrust_per_gamma=1.0)
    s = ap.SetpointShaper(p)
    assert s.on_command(0.0, 0.1, gamma_measured=0.02) == pytest.approx(0.02)  # starts measured
    for k in range(1, 11):
        s.on_command(0.1 * k, 0.1, 0.0)
    assert s.gamma_cmd == pytest.approx(0.02 + 0.1, abs=1e-12)  # 1 s at 0.1 rad/s
    t = s.target(bank_ros=0.4, yaw_ned=1.0, airspeed=18.0)
    assert (t.roll, t.yaw) == (0.4, 1.0)
    assert t.pitch == pytest.approx(0.12 + math.radians(3))
    assert t.thrust == pytest.approx(0.5 + 0.05 * 2.0 + math.sin(0.12))
    assert t.type_mask == ap.ATTITUDE_TARGET_TYPEMASK_BODY_RATES_IGNORE
    assert ap.euler_from_wxyz(*t.q) == pytest.approx((t.roll, t.pitch, t.yaw))
    for k in range(11, 100):
        s.on_command(0.1 * k, 1.0, 0.0)
    assert s.gamma_cmd == pytest.approx(math.radians(10))      # bounded
    s.on_command(100.0, -1.0, 0.0)                              # a 90 s gap: one max_step
    assert s.gamma_cmd == pytest.approx(math.radians(10) - 0.2)
    tecs = ap.SetpointShaper(ap.SetpointParams(thrust_mode="autopilot"))
    tecs.on_command(0.0, 0.0, 0.0)
    target = tecs.target(0.0, 0.0, None)
    assert target.type_mask == 7 | 64 and target.thrust == 0.0
    with pytest.raises(ValueError, match="thrust_mode"):
        ap.SetpointParams(thrust_mode="tecs")


def test_odometry_state_uses_the_flight_path_angle():
    tel = ap.Telemetry(attitude=(0.2, 0.09, 0.5), velocity_ned=(10.0, 5.0, -1.0))
    s = ap.odometry_state(tel, (1.0, 2.0, 3.0))
    assert s.velocity == (5.0, 10.0, 1.0)
    assert s.bank == 0.2 and s.yaw == pytest.approx(math.pi / 2 - 0.5)
    assert s.gamma == pytest.approx(math.atan2(1.0, math.hypot(10.0, 5.0)))


def test_modes():
    armed_guided = ap.decode_mode(3, 128 | 1, 15)
    assert (armed_guided.mode, armed_guided.armed, armed_guided.accepts_setpoints) == \
        ("GUIDED", True, True)
    assert not ap.decode_mode(3, 1, 5).accepts_setpoints            # FBWA, disarmed
    offboard = ap.decode_mode(12, 128 | 1, 6 << 16)
    assert offboard.mode == "OFFBOARD" and offboard.accepts_setpoints
    assert ap.decode_mode(12, 1, (4 << 16) | (4 << 24)).mode == "AUTO.MISSION"


def test_link_supervisor_gates_setpoints():
    link = ap.LinkSupervisor(link_timeout=3.0, cmd_timeout=0.5)
    assert not link.may_send(0.0)
    link.on_heartbeat(0.0)
    link.on_command(0.0)
    assert link.may_send(0.1) and not link.offboard_ready(0.5)
    link.on_command(1.0)
    assert link.may_send(1.2) and link.offboard_ready(1.2)        # > 1 s of stream
    assert not link.may_send(1.6)                                 # cmd silent 0.6 s
    link.on_command(2.0)
    assert link.may_send(2.0) and not link.offboard_ready(2.5)    # the stream restarted
    link.on_command(3.1)
    assert not link.may_send(3.1)                                  # heartbeat 3.1 s old
    assert link.state is ap.LinkState.LOST
    link.on_heartbeat(4.0)
    assert link.pop_events() == [ap.LinkEvent.CONNECTED, ap.LinkEvent.LOST,
                                 ap.LinkEvent.RESTORED]
