"""Head-to-head counting of the benchmark (tools/bench/head_to_head.py) on known tables."""

from liepc_guidance.tools.bench import head_to_head as h2h


def _loiter(capture, xt, reversals=2, rate=50.0):
    return {"loiter": {"capture_s": capture, "xt_rms_second_half_m": xt},
            "smoothness": {"bank_reversals": reversals, "bank_rate_rms_deg_s": rate},
            "violations": 0}


def _route(reached, total, finish, overshoot):
    return {"waypoints_reached": reached, "waypoints_total": total, "finish_s": finish,
            "overshoot_max_m": overshoot, "violations": 0,
            "smoothness": {"bank_reversals": 3, "bank_rate_rms_deg_s": 100.0}}


def test_wins_losses_ties_and_failures_are_counted():
    table = {
        # ours captures sooner (win), holds 0.01 m worse (tie), is 20 deg/s rougher (loss)
        "circle": {"liepc_best": _loiter(10.0, 0.03, rate=70.0), "npfg": _loiter(15.0, 0.02)},
        # the peer never captures: ours wins capture whatever its time
        "tight": {"liepc_best": _loiter(90.0, 0.5), "npfg": _loiter(None, 30.0)},
        # the peer skips a waypoint and finishes sooner: its finish is not compared
        "route": {"liepc_best": _route(3, 3, 100.0, 5.0), "npfg": _route(2, 3, 60.0, 300.0)},
        "only_ours": {"liepc_best": _loiter(1.0, 0.0)},
    }
    wins, losses = h2h.tally(table, "npfg")
    won = {(o.scenario, o.metric.name) for o in wins}
    lost = {(o.scenario, o.metric.name) for o in losses}
    assert won == {("circle", "loiter capture"), ("tight", "loiter capture"),
                   ("tight", "loiter XT RMS 2nd half"), ("route", "route overshoot max"),
                   ("route", "waypoints missed")}
    assert lost == {("circle", "bank-rate RMS")}
    assert not any(o.metric.name == "finish" for o in wins + losses)
    text = "\n".join(h2h.markdown_lines(table, "kinematic"))
    assert "better on 5, worse on 1" in text
    assert "| circle | bank-rate RMS deg/s | 70 | 50 |" in text


def test_a_failed_flight_of_ours_is_a_loss_and_the_margin_says_so():
    table = {"tight": {"liepc_best": _loiter(None, 30.0), "l1": _loiter(40.0, 0.1)}}
    _, losses = h2h.tally(table, "l1")
    capture = next(o for o in losses if o.metric.name == "loiter capture")
    assert capture.ours == h2h.FAILED and capture.margin == h2h.FAILED
    assert "| tight | loiter capture s | fail | 40 |" in "\n".join(
        h2h.markdown_lines(table, "kinematic", peers=("l1",)))


def test_a_finish_lost_to_a_peer_that_left_the_climb_waypoint_below_is_named():
    ours = {**_route(2, 2, 85.0, 0.0), "reach_altitude_error_max_m": 39.0}
    peer = {**_route(2, 2, 62.0, 0.0), "reach_altitude_error_max_m": 253.0}
    honest = {**_route(2, 2, 80.0, 0.0), "reach_altitude_error_max_m": 41.0}
    table = {"climb": {"liepc_best": ours, "npfg": peer, "l1": honest}}
    wins, losses = h2h.tally(table, "npfg")
    assert {(o.metric.name, o.ours, o.peer) for o in losses} == {("finish", 85.0, 62.0)}
    assert [(o.metric.name, o.ours, o.peer) for o in wins] == [
        ("altitude error at reach", 39.0, 253.0)]
    text = "\n".join(h2h.markdown_lines(table, "kinematic"))
    assert "climb: npfg left a waypoint 253 m off its altitude (liepc_best: 39 m)" in text
    # a peer at the altitude (within the tie band) is a plain finish loss, no note
    _, l1_losses = h2h.tally(table, "l1")
    assert h2h.finish_notes(table, l1_losses, "l1") == []
    assert "l1 left" not in text


def test_a_line_never_captured_loses_and_its_xt_rms_is_compared():
    def line(capture, xt):
        return {"waypoints_reached": 1, "waypoints_total": 2, "finish_s": None,
                "violations": 0, "line": {"capture_s": capture, "xt_rms_m": xt}}

    table = {"late": {"liepc_best": line(30.0, 4.0), "npfg": line(20.0, 1.0)},
             "never": {"liepc_best": line(None, None), "l1": line(40.0, 3.0)},
             "tie": {"liepc_best": line(20.5, 1.05), "npfg": line(20.0, 1.0)}}
    wins, losses = h2h.tally(table, "npfg")
    assert not wins
    assert {(o.scenario, o.metric.name) for o in losses} == {
        ("late", "line capture"), ("late", "line XT RMS after capture")}
    _, losses = h2h.tally(table, "l1")
    assert [(o.scenario, o.metric.name, o.margin) for o in losses] == [
        ("never", "line capture", h2h.FAILED)]
