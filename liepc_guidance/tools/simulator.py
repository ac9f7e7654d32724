"""Offline closed-loop simulator: guidance + plant, no ROS.

The guidance runs at ``control_rate`` Hz; between updates the plant integrates with
the command held (zero-order hold), ``substeps`` plant steps per control period. The plant
is any :class:`sim_node.backend.PlantSpec`: the kinematic plant (default, built from the
guidance's own parameters) or the JSBSim plant (:class:`sim_node.jsbsim_plant.JSBSimParams`).
The result holds one row per control update (the state the guidance saw and what it
commanded), which is exactly what the ROS lockstep mode produces.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from liepc_guidance.core.events import Event, EventKind, waypoints_reached
from liepc_guidance.core.guidance import AircraftState, Guidance, GuidanceConfig
from liepc_guidance.core.metrics import FlightSeries
from liepc_guidance.core.mission import Mission
from sim_node.backend import PlantSpec, make_plant
from sim_node.plant import PlantParams
from sim_node.plant_args import PlantChoice


@dataclass
class SimResult(FlightSeries):
    """Time series of a closed-loop run, with whether the mission completed.

    A :class:`FlightSeries` (one row per control update: the state the guidance saw and
    what it commanded) plus ``completed``, True if the mission finished before ``t_max``,
    and the plant's true ``airspeed`` (m/s) at each update (JSBSim: it drops in a climb;
    the kinematic plant's is V) and its true bank ``bank_true`` (rad, paper sign: the
    airframe's roll, which may pass a command saturated at the bank limit).
    """

    name: str = "simulation"
    completed: bool = False
    airspeed: np.ndarray = field(default_factory=lambda: np.zeros(0))
    bank_true: np.ndarray = field(default_factory=lambda: np.zeros(0))

    def waypoints_reached(self) -> int:
        """Number of waypoints reached (:func:`liepc_guidance.core.events.waypoints_reached`)."""
        return waypoints_reached([e for _, e in self.events])

    def finish_time(self) -> float:
        """Time of the mission-completed event, or NaN."""
        return next((t for t, e in self.events if e.kind is EventKind.MISSION_COMPLETED),
                    math.nan)


def simulate(mission: Mission, config: GuidanceConfig, initial: np.ndarray,
             t_max: float, control_rate: float = 50.0, plant: PlantSpec | None = None,
             substeps: int = 1, stop_when_done: bool = True,
             angles_from_velocity: bool = False,
             choice: PlantChoice | None = None) -> SimResult:
    """Fly ``mission`` from ``initial`` = [x, y, z, psi, gamma] for up to ``t_max`` s.

    ``angles_from_velocity``: the guidance takes psi and gamma as the course and
    flight-path angle of the measured velocity (the guidance node's parameter of that name).
    ``choice``: a tool's ``--plant/--aircraft`` (:class:`sim_node.plant_args.PlantChoice`);
    a JSBSim choice maps ``plant`` (kinematic PlantParams: wind, noise) onto its airframe
    and ``config`` onto the airframe's V, bounds and defaults, and takes psi and gamma from
    the velocity. None or kinematic: fly ``plant`` and ``config`` as given.
    """
    if not control_rate > 0 or not t_max > 0 or substeps < 1:
        raise ValueError("control_rate and t_max must be positive, substeps >= 1")
    plant_params = plant or PlantParams(speed=config.params.speed,
                                        gravity=config.params.gravity,
                                        bank_max=config.params.bank_max,
                                        gamma_max=config.params.gamma_max,
                                        gamma_rate_max=config.params.gamma_rate_max)
    if choice is not None and choice.kind != "kinematic":
        config, plant_params, angles_from_velocity = choice.apply(config, plant_params)
    sim = make_plant(plant_params, initial)

    def observe() -> AircraftState:
        m = sim.measurement()
        # The bank as the odometry's attitude carries it (roll, ROS sign; noisy with noise).
        state = AircraftState(m.state, m.velocity, -m.attitude[0])
        return state.with_velocity_angles() if angles_from_velocity else state

    guidance = Guidance(config)
    dt = 1.0 / control_rate
    steps = int(round(t_max * control_rate))
    rows: dict[str, list] = {k: [] for k in ("t", "state", "reference", "bank", "gamma_rate",
                                               "h", "point_error", "cross_track", "leg",
                                               "waypoint", "airspeed", "bank_true")}
    events: list[tuple[float, Event]] = []
    guidance.start(mission, 0.0, observe())
    completed = False
    for k in range(steps + 1):
        t = k / control_rate  # = stamp_ns / 1e9 of the ROS lockstep run, bit for bit
        out = guidance.step(t, observe(), dt)
        events.extend((t, e) for e in out.events)
        rows["t"].append(t)
        rows["state"].append(sim.state[:5].copy())
        rows["reference"].append(out.reference)
        rows["bank"].append(out.bank)
        rows["gamma_rate"].append(out.gamma_rate)
        rows["h"].append(out.h)
        rows["point_error"].append(out.point_error)
        rows["cross_track"].append(out.cross_track)
        rows["leg"].append(out.leg_index)
        rows["waypoint"].append(out.waypoint_index)
        rows["airspeed"].append(sim.airspeed)
        rows["bank_true"].append(sim.state[5])
        if out.done:
            completed = True
            if stop_when_done:
                break
        for _ in range(substeps):
            sim.step(dt / substeps, out.bank, out.gamma_rate)
    arrays = {k: np.asarray(v) for k, v in rows.items()}
    return SimResult(**arrays, events=events, completed=completed)
