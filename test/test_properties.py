"""Property-based tests of the ROS-free core (hypothesis).

What must hold whatever the input:

* the controller and ``Guidance.step`` return finite commands inside their bounds for
  any finite state within a wide envelope, any reference and any valid mission;
* angles are handled modulo 2*pi: adding whole turns to the measured heading or to the
  reference heading does not change the command, and a heading that crosses +-pi (as
  odometry reports it, wrapped) gives a continuous command;
* the mission parser accepts a document or raises :class:`MissionError`, never another
  exception, for arbitrary JSON-like values, YAML/JSON text and bytes;
* every mission that parses can be flown for a few steps.

Example counts are kept small enough for the default run (a few seconds each); set
``HYPOTHESIS_PROFILE=thorough`` for a 25 times longer search.
"""

import contextlib
import json
import math
import os

import numpy as np
import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from liepc_guidance.core.controller import (
    AdaptiveStep,
    LiePredictiveController,
    Weights,
    paper_weights,
)
from liepc_guidance.core.guidance import AircraftState, Guidance, GuidanceConfig
from liepc_guidance.core.mission import Limits, MissionError, parse_mission
from liepc_guidance.core.models import ModelParams, make_model
from liepc_guidance.core.references import RefSample, wrap_angle
from liepc_guidance.core.route import UnservableRouteError
from liepc_guidance.core.types import FlyableParams
from sim_node.plant import Plant, PlantParams

settings.register_profile("default", max_examples=120, deadline=None,
                          suppress_health_check=[HealthCheck.too_slow])
settings.register_profile("thorough", max_examples=3000, deadline=None,
                          suppress_health_check=[HealthCheck.too_slow])
PROFILE = os.environ.get("HYPOTHESIS_PROFILE", "default")
settings.load_profile(PROFILE)


def examples(n: int) -> int:
    """Example count of a test: ``n`` by default, 25 times more with the thorough profile."""
    return 25 * n if PROFILE == "thorough" else n

PARAMS = ModelParams()
RMIN = PARAMS.min_turn_radius
TWO_PI = 2.0 * math.pi
MODELS = ("planar", "3d")
LAWS = ("liepc", "l1")
# Heading weighted 100x the paper's: a heading error that is not wrapped shows up in u.
HEADING_HEAVY = {
    "planar": Weights(q_coeff=(1.0, 1.0, 100.0), q_h_power=(0.0, 0.0, 0.0), r_diag=(1.0,)),
    "3d": Weights(q_coeff=(1.0, 1.0, 1.0, 100.0, 1.0), q_h_power=(0.0,) * 5, r_diag=(1.0, 1.0)),
}


def finite(lo: float, hi: float) -> st.SearchStrategy[float]:
    return st.floats(lo, hi, allow_nan=False, allow_infinity=False)


# -- strategies: states, references, missions -------------------------------------------------

# The envelope: 100 km around home, -5 km .. 20 km altitude, heading any number of turns
# (odometry wraps it, a caller may not), flight-path angle up to 10x its bound.
positions = st.tuples(finite(-1e5, 1e5), finite(-1e5, 1e5), finite(-5e3, 2e4))
states = st.builds(lambda p, psi, gamma: np.array([*p, psi, gamma]),
                   positions, finite(-60.0, 60.0), finite(-0.5, 0.5))


@st.composite
def ref_samples(draw) -> RefSample:
    """Any reference state with bounded first and second derivatives."""
    q = [*draw(positions), draw(finite(-60.0, 60.0)), draw(finite(-0.1, 0.1))]
    dq = draw(st.lists(finite(-300.0, 300.0), min_size=5, max_size=5))
    ddq = draw(st.lists(finite(-100.0, 100.0), min_size=5, max_size=5))
    return RefSample(np.array([q, dq, ddq]))


coord = finite(-2e4, 2e4)
point3 = st.tuples(coord, coord, finite(-1e3, 5e3)).map(list)
point2 = st.tuples(coord, coord).map(list)


def waypoint_legs() -> st.SearchStrategy[dict]:
    return st.fixed_dictionaries(
        {"type": st.just("waypoints"), "waypoints": st.lists(point3, min_size=1, max_size=5)},
        optional={"acceptance_radius": finite(1.0, 500.0),
                  "switching": st.sampled_from(["variable_range", "acceptance"]),
                  "reference": st.sampled_from(["waypoint", "route"]),
                  "h": finite(0.05, 2.0),
                  "adaptive": st.booleans()})


def loiter_legs() -> st.SearchStrategy[dict]:
    end = st.one_of(st.fixed_dictionaries({"duration": finite(0.5, 600.0)}),
                    st.fixed_dictionaries({"turns": finite(0.1, 3.0)}),
                    st.just({}))
    body = st.fixed_dictionaries(
        {"type": st.just("loiter"),
         "pattern": st.sampled_from(["circle", "racetrack", "figure8"]),
         "center": point2,
         "radius": finite(RMIN, 5e3),
         "altitude": finite(-1e3, 5e3)},
        optional={"length": finite(0.0, 2e4),
                  "heading_deg": finite(-720.0, 720.0),
                  "direction": st.sampled_from(["ccw", "cw"]),
                  "entry": st.sampled_from(["dubins", "paper"]),
                  "phase": st.sampled_from(["time", "path"]),
                  "h": finite(0.05, 2.0),
                  "adaptive": st.booleans()})
    return st.builds(lambda b, e: {**b, **e}, body, end)


mission_docs = st.fixed_dictionaries(
    {"legs": st.lists(st.one_of(waypoint_legs(), loiter_legs()), min_size=1, max_size=3)},
    optional={"name": st.text(max_size=12)})

# JSON-like values, with the schema's own words mixed in so that the search reaches the
# validation of individual fields and not only the top-level checks.
SCHEMA_WORDS = ["name", "legs", "description", "type", "waypoints", "loiter", "pattern",
                "circle", "racetrack", "figure8", "center", "radius", "altitude", "length",
                "heading_deg", "direction", "duration", "turns", "entry", "phase",
                "adaptive", "acceptance_radius", "switching", "reference", "route",
                "variable_range", "dubins", "paper", "time", "path", "ccw", "cw"]
keys = st.one_of(st.sampled_from(SCHEMA_WORDS), st.text(max_size=8))
scalars = st.one_of(st.none(), st.booleans(), st.integers(), st.integers(-10**400, 10**400),
                    st.floats(), st.text(max_size=10), st.sampled_from(SCHEMA_WORDS))
json_values = st.recursive(
    scalars,
    lambda inner: st.one_of(st.lists(inner, max_size=5),
                            st.dictionaries(keys, inner, max_size=6)),
    max_leaves=30)
# Text that looks like YAML: its punctuation, anchors, tags, numbers and schema words.
yaml_fragments = st.one_of(
    st.sampled_from([":", "- ", "[", "]", "{", "}", ",", "&a ", "*a", "!!", "!!binary ",
                     "!!timestamp ", "!!float ", "!!set ", "? ", "<<: ", "|", ">", "#",
                     "'", '"', "\n", "  ", "0x", "1e400", ".inf", ".nan", "2001-13-45",
                     "9" * 5000, "\\ud800", "\t", "%YAML 1.1\n", "---\n", "..."]),
    st.sampled_from(SCHEMA_WORDS), st.integers().map(str), st.text(max_size=5))
yaml_like_text = st.lists(yaml_fragments, max_size=40).map("".join)
surrogate_text = st.text(st.characters(min_codepoint=0xD7F0, max_codepoint=0xE010), max_size=8)


def parse(doc):
    """Parse with the aircraft's R_min; return the Mission or the MissionError."""
    try:
        return parse_mission(doc, RMIN)
    except MissionError as exc:
        assert str(exc), "a MissionError must say what is wrong"
        return exc


# -- controller ------------------------------------------------------------------------------


@given(model_name=st.sampled_from(MODELS), x=states, ref=ref_samples(),
       h=finite(0.05, 2.0), adaptive=st.booleans(), heavy=st.booleans(),
       dt=st.sampled_from([0.005, 0.02, 0.1]), t=finite(0.0, 1e4))
def test_controller_commands_are_finite_and_within_bounds(model_name, x, ref, h, adaptive,
                                                          heavy, dt, t):
    model = make_model(model_name)
    weights = HEADING_HEAVY[model_name] if heavy else paper_weights(model_name)
    step = AdaptiveStep(enabled=adaptive)
    ctrl = LiePredictiveController(model, weights, h=h, adaptive=step)
    res = ctrl.compute(t, model.from_full(x), ref, dt)
    lo, hi = model.control_bounds()
    assert np.all(np.isfinite(res.u)), res
    assert np.all(res.u >= lo - 1e-12) and np.all(res.u <= hi + 1e-12), res.u
    if adaptive:
        assert step.h_min <= res.h <= step.h_max
    else:
        assert res.h == h
    if model_name == "3d":
        # The flight-path-angle bound holds over the next period, or gamma heads back.
        gamma, gamma_next = x[4], x[4] + dt * res.u[1]
        if abs(gamma) <= PARAMS.gamma_max:
            assert abs(gamma_next) <= PARAMS.gamma_max + 1e-9
        else:
            assert abs(gamma_next) < abs(gamma)


@given(model_name=st.sampled_from(MODELS), x=states, ref=ref_samples(),
       turns=st.integers(-3, 3), ref_turns=st.integers(-3, 3), adaptive=st.booleans(),
       heavy=st.booleans())
def test_whole_turns_of_heading_do_not_change_the_command(model_name, x, ref, turns,
                                                          ref_turns, adaptive, heavy):
    model = make_model(model_name)
    weights = HEADING_HEAVY[model_name] if heavy else paper_weights(model_name)

    def command(x_full, ref_sample):
        ctrl = LiePredictiveController(model, weights, h=0.5,
                                       adaptive=AdaptiveStep(enabled=adaptive))
        return ctrl.compute(1.0, model.from_full(x_full), ref_sample, 0.02).u

    shifted_x = x.copy()
    shifted_x[3] += turns * TWO_PI
    derivs = ref.derivs.copy()
    derivs[0, 3] += ref_turns * TWO_PI
    base = command(x, ref)
    np.testing.assert_allclose(command(shifted_x, RefSample(derivs)), base,
                               rtol=1e-6, atol=1e-6)


# -- guidance --------------------------------------------------------------------------------


def make_guidance(model_name: str, heavy: bool = False, wind: bool = False,
                  law: str = "liepc") -> Guidance:
    weights = HEADING_HEAVY[model_name] if heavy else None
    # No state filter: these properties are of the law, sample by sample (the filter
    # deliberately mixes a sample with the ones before it).
    return Guidance(GuidanceConfig(model=model_name, law=law, params=ModelParams(),
                                   weights=weights, wind_estimation=wind,
                                   flyable=FlyableParams(filter_time=0.0)))


def assert_bounded(out, mission) -> None:
    assert math.isfinite(out.bank) and abs(out.bank) <= PARAMS.bank_max + 1e-12, out
    assert math.isfinite(out.gamma_rate), out
    assert abs(out.gamma_rate) <= PARAMS.gamma_rate_max + 1e-12, out
    # The L1 law has no prediction interval and reports NaN (documented in l1.py).
    assert (math.isfinite(out.h) and out.h > 0) or math.isnan(out.h)
    assert 0 <= out.leg_index < len(mission.legs)
    if not out.hold:
        assert np.all(np.isfinite(out.reference)), out
        assert math.isfinite(out.point_error) and math.isfinite(out.cross_track)


@contextlib.contextmanager
def refused_routes_end_the_flight():
    """A ``reference: route`` leg that cannot serve a waypoint is refused, not flown.

    Issue 13: nothing is silently skipped. The node holds and reports it; offline,
    ``Guidance.start`` / ``step`` raise ``UnservableRouteError`` naming the waypoint (found:
    one waypoint 1 m above the start with a 1 m acceptance radius). The flight ends there.
    """
    try:
        yield
    except UnservableRouteError as err:
        assert "cannot be served" in str(err) and err.index >= 0


@given(doc=mission_docs, model_name=st.sampled_from(MODELS), start=states,
       visits=st.lists(st.tuples(states, st.tuples(finite(-300, 300), finite(-300, 300),
                                                   finite(-50, 50))), min_size=1, max_size=4),
       wind=st.booleans(), law=st.sampled_from(LAWS))
@settings(max_examples=examples(60))
def test_guidance_step_is_bounded_for_any_state_and_mission(doc, model_name, start, visits,
                                                            wind, law):
    mission = parse(doc)
    if isinstance(mission, MissionError):
        return  # e.g. a figure-8 whose length is below 2R: rejected, nothing to fly
    with refused_routes_end_the_flight():
        guidance = make_guidance(model_name, wind=wind, law=law)
        guidance.start(mission, 0.0, AircraftState(start))
        # Arbitrary jumps between states: the step must stay sane even for nonsense input.
        for k, (state, velocity) in enumerate(visits, start=1):
            out = guidance.step(0.02 * k, AircraftState(state, np.array(velocity)), 0.02)
            assert_bounded(out, mission)


@given(doc=mission_docs, model_name=st.sampled_from(MODELS), start=states,
       turns=st.integers(-2, 2).filter(bool), heavy=st.booleans(),
       law=st.sampled_from(LAWS))
@settings(max_examples=examples(50))
def test_guidance_command_is_invariant_to_whole_turns_of_heading(doc, model_name, start,
                                                                 turns, heavy, law):
    mission = parse(doc)
    if isinstance(mission, MissionError):
        return

    def output(psi: float):
        guidance = make_guidance(model_name, heavy=heavy, law=law)
        # Same start (the loiter entry phase is chosen there), then the heading given.
        guidance.start(mission, 0.0, AircraftState(start))
        state = start.copy()
        state[3] = psi
        return guidance.step(0.02, AircraftState(state), 0.02)

    refused = True
    with refused_routes_end_the_flight():   # the same start: both refused, or neither
        a, b = output(start[3]), output(start[3] + turns * TWO_PI)
        refused = False
    if refused:
        return
    assert a.leg_index == b.leg_index and a.waypoint_index == b.waypoint_index
    if abs(b.bank - a.bank) > 1e-6:
        # Only a tie may differ: the aircraft heading exactly away from the target, where
        # the turn direction is decided by rounding and the command is discontinuous in
        # psi itself, whichever way psi is written.
        left, right = output(start[3] - 1e-7), output(start[3] + 1e-7)
        assert abs(left.bank - right.bank) > 0.5 * abs(b.bank - a.bank), (a, b)
    assert b.gamma_rate == pytest.approx(a.gamma_rate, abs=1e-6)


def bank_at(model_name: str, mission_doc: dict, heavy: bool, t0: float,
            states: list[np.ndarray]) -> np.ndarray:
    """Bank commands of one guidance started at ``states[0]`` for a sequence of states."""
    mission = parse_mission(mission_doc, RMIN)
    guidance = make_guidance(model_name, heavy=heavy)
    guidance.start(mission, t0, AircraftState(states[0]))
    return np.array([guidance.step(t0 + 1e-3 * k, AircraftState(s), 0.02).bank
                     for k, s in enumerate(states)])


LAP = TWO_PI * 1000.0 / PARAMS.speed
SWEEPS = {
    # Flying west towards a waypoint due west: psi and the bearing both cross +-pi.
    "waypoint_west": ({"legs": [{"type": "waypoints", "waypoints": [[-8000.0, 0.0, 500.0]]}]},
                      (0.0, 0.0, 400.0), 20.0, 0.0),
    # Ten laps into a ccw circle, at its north point: the reference heading is unwrapped
    # (about 21*pi) while odometry's is wrapped to (-pi, pi].
    "loiter_ccw": ({"legs": [{"type": "loiter", "pattern": "circle", "center": [0.0, 1000.0],
                              "radius": 1000.0, "altitude": 500.0, "entry": "paper"}]},
                   (0.0, 2000.0, 500.0), 0.0, 10.25 * LAP),
}


@pytest.mark.parametrize("model_name", MODELS)
@pytest.mark.parametrize("heavy", [False, True], ids=["paper_weights", "heading_heavy"])
@pytest.mark.parametrize("case", sorted(SWEEPS))
def test_command_is_continuous_when_heading_crosses_pi(model_name, heavy, case):
    doc, (x, y, z), lateral, t0 = SWEEPS[case]
    # A sweep of psi across +-pi (0.1 mrad a sample) while the aircraft slides north
    # so that a waypoint's bearing crosses +-pi too: wrapped as odometry reports it, and
    # unwrapped. The two must agree sample for sample.
    psis = np.linspace(math.pi - 0.05, math.pi + 0.05, 1001)
    ys = y + np.linspace(-lateral, lateral, len(psis))
    sweep = {wrapped: bank_at(model_name, doc, heavy, t0, [
        np.array([x, yk, z, wrap_angle(p) if wrapped else p, 0.0])
        for p, yk in zip(psis, ys, strict=True)]) for wrapped in (True, False)}
    np.testing.assert_allclose(sweep[True], sweep[False], atol=1e-7)
    # Continuity at the crossing itself: the jump between psi = pi - eps and the wrapped
    # psi = -pi + eps vanishes with eps (far from a waypoint the law is high-gain, about
    # 4000 rad of bank per rad of heading, so only a vanishing step shows continuity).
    # Each side is the first command of its own guidance: the command sent after it also
    # depends on the history (the virtual roll lag, FlyableParams.command_lag).
    jumps = []
    for eps in (1e-6, 1e-9):
        a, b = (bank_at(model_name, doc, heavy, t0, [np.array([x, y, z, psi, 0.0])])[0]
                for psi in (math.pi - eps, -math.pi + eps))
        jumps.append(abs(b - a))
    assert jumps[1] < 1e-4 and jumps[1] <= jumps[0] + 1e-12, jumps


@given(doc=mission_docs, model_name=st.sampled_from(MODELS), start=states,
       bank_tau=st.sampled_from([0.0, 0.5]), exact=st.booleans(), law=st.sampled_from(LAWS))
@settings(max_examples=examples(50))
def test_missions_that_parse_can_be_flown_closed_loop(doc, model_name, start, bank_tau, exact,
                                                      law):
    mission = parse(doc)
    if isinstance(mission, MissionError):
        return
    plant = Plant(PlantParams(bank_tau=bank_tau, exact=exact), start)
    guidance = make_guidance(model_name, law=law)
    dt = 0.1
    with refused_routes_end_the_flight():
        guidance.start(mission, 0.0, AircraftState(plant.measure(), plant.ground_velocity()))
        for k in range(1, 31):
            out = guidance.step(k * dt, AircraftState(plant.measure(), plant.ground_velocity()),
                                dt)
            assert_bounded(out, mission)
            plant.step(dt, out.bank, out.gamma_rate)
            assert np.all(np.isfinite(plant.state))
            assert abs(plant.state[4]) <= max(abs(start[4]), PARAMS.gamma_max) + 1e-9


# -- mission parser --------------------------------------------------------------------------


def as_json(value) -> str | None:
    try:
        return json.dumps(value)
    except (TypeError, ValueError):
        return None


def as_yaml(value) -> str | None:
    try:
        return yaml.safe_dump(value)
    except (yaml.YAMLError, ValueError):
        return None


@given(value=json_values)
@settings(max_examples=examples(200))
def test_parser_accepts_or_raises_mission_error_for_any_json_value(value):
    documents = [value, as_json(value), as_yaml(value), {"legs": value},
                 {"name": "x", "legs": [value]}]
    for doc in documents:
        if doc is None:
            continue
        result = parse(doc)
        if not isinstance(result, MissionError):
            assert result.legs, "an accepted mission has legs"


@st.composite
def mutated_missions(draw) -> dict:
    """A valid mission with one field of one leg replaced, added or removed."""
    doc = draw(mission_docs)
    leg = draw(st.sampled_from(doc["legs"]))
    key = draw(st.one_of(st.sampled_from(sorted(leg)), keys))
    if draw(st.booleans()) and key in leg:
        del leg[key]
    else:
        leg[key] = draw(json_values)
    return doc


@given(doc=mutated_missions(), model_name=st.sampled_from(MODELS), start=states)
@settings(max_examples=examples(150))
def test_mutated_missions_are_rejected_cleanly_or_flown(doc, model_name, start):
    for form in (doc, as_json(doc), as_yaml(doc)):
        if form is None:
            continue
        mission = parse(form)
        if isinstance(mission, MissionError):
            continue
        guidance = make_guidance(model_name)
        with refused_routes_end_the_flight():
            guidance.start(mission, 0.0, AircraftState(start))
            for k in range(1, 4):
                assert_bounded(guidance.step(0.02 * k, AircraftState(start), 0.02), mission)


@given(text=st.one_of(st.text(), yaml_like_text, surrogate_text))
@settings(max_examples=examples(300))
def test_parser_accepts_or_raises_mission_error_for_any_text(text):
    parse(text)
    try:
        data = text.encode("utf-8")
    except UnicodeEncodeError:
        return
    parse(data)


@given(data=st.binary(max_size=300))
@settings(max_examples=examples(150))
def test_parser_accepts_or_raises_mission_error_for_any_bytes(data):
    parse(data)


# -- mission parser: hostile documents (explicit examples) -----------------------------------

LIMITS = Limits()
VALID_LEG = {"type": "waypoints", "waypoints": [[1000.0, 0.0, 0.0]]}


def nested(depth: int) -> str:
    return "legs: " + "[" * depth + "]" * depth


def alias_bomb(fanout: int, levels: int) -> str:
    names = "abcdefghij"[:levels]
    rows = [f"  - &a [{', '.join(['1'] * fanout)}]"]
    rows += [f"  - &{n} [{', '.join([f'*{p}'] * fanout)}]"
             for p, n in zip(names, names[1:], strict=False)]
    return "legs: [{type: waypoints, waypoints: [[1, 2, 3]]}]\ndescription:\n" + "\n".join(rows)


HOSTILE = {
    "too_large": "name: big\ndescription: '" + "x" * (LIMITS.max_bytes + 10) + "'\n"
                 "legs: [{type: waypoints, waypoints: [[1, 2, 3]]}]\n",
    "too_deep_yaml": nested(LIMITS.max_depth + 5),
    "deep_beyond_recursion_limit": "[" * 100_000,
    "too_deep_json": '{"legs": ' + "[" * 50 + "]" * 50 + "}",
    "too_many_waypoints": json.dumps({"legs": [{"type": "waypoints", "waypoints": [
        [float(i), 0.0, 0.0] for i in range(1, LIMITS.max_waypoints + 2)]}]}),
    "too_many_legs": json.dumps({"legs": [VALID_LEG] * (LIMITS.max_legs + 1)}),
    "not_utf8": b"name: \xff\xfe\nlegs: []\n",
    "surrogate": "name: \ud800\nlegs: [{type: waypoints, waypoints: [[1, 2, 3]]}]\n",
    "int_beyond_float": "legs: [{type: waypoints, waypoints: [[1" + "0" * 400 + ", 0, 0]]}]",
    "int_beyond_str_digits": '{"legs": [{"type": "waypoints", "waypoints": [[1'
                             + "0" * 5000 + ", 0, 0]]}]}",
    "radius_beyond_float": "legs: [{type: loiter, pattern: circle, center: [0, 0], "
                           "altitude: 0, radius: 1" + "0" * 400 + "}]",
    "invalid_date": "name: 2001-13-45\nlegs: []\n",
    "binary_tag": "name: !!binary '%%%'\nlegs: []\n",
    "python_tag": "legs: !!python/object/apply:os.system ['true']\n",
    "alias_cycle": "legs: &a [*a]\n",
    # "Billion laughs": 20^6 = 6.4e7 leaves from a few hundred bytes of aliases, inside
    # the depth limit and in a field the schema leaves free.
    "alias_expansion": alias_bomb(fanout=20, levels=6),
    # Finite but absurd: squared distances overflow, the loiter entry finds no path.
    "extent_waypoint": "legs: [{type: waypoints, waypoints: [[1.0e+308, 0, 0]]}]",
    "extent_center": "legs: [{type: loiter, pattern: circle, center: [1.0e+308, 0], "
                     "radius: 500, altitude: 0}]",
    "extent_radius": "legs: [{type: loiter, pattern: circle, center: [0, 0], "
                     "radius: 1.0e+300, altitude: 0}]",
    "extent_altitude": "legs: [{type: loiter, pattern: circle, center: [0, 0], "
                       "radius: 500, altitude: 1.7e+308}]",
    "json_not_mapping": "[1, 2, 3]",
    "empty": "   \n",
    "nan_coordinate": '{"legs": [{"type": "waypoints", "waypoints": [[NaN, 0, 0]]}]}',
    "inf_coordinate": "legs: [{type: waypoints, waypoints: [[.inf, 0, 0]]}]",
}


@pytest.mark.parametrize("name", sorted(HOSTILE))
def test_hostile_documents_are_rejected_with_a_reason(name):
    result = parse(HOSTILE[name])
    assert isinstance(result, MissionError), f"{name} was accepted"


def test_limits_at_the_boundary_are_accepted():
    wps = [[float(i), 0.0, 0.0] for i in range(1, LIMITS.max_waypoints + 1)]
    mission = parse_mission(json.dumps({"legs": [{"type": "waypoints", "waypoints": wps}]}))
    assert len(mission.legs[0].waypoints) == LIMITS.max_waypoints
    mission = parse_mission(json.dumps({"legs": [VALID_LEG] * LIMITS.max_legs}))
    assert len(mission.legs) == LIMITS.max_legs


def test_flow_style_yaml_mapping_is_yaml_not_broken_json():
    mission = parse_mission("{name: flow, legs: [{type: waypoints, waypoints: [[1, 2, 3]]}]}")
    assert mission.name == "flow"
    assert mission.legs[0].waypoints.tolist() == [[1.0, 2.0, 3.0]]
