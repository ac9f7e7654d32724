"""Monte Carlo campaigns: dispersions reproducible from a seed, parallel = serial, percentiles."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from liepc_guidance.tools import bench, scenarios
from liepc_guidance.tools.bench import monte_carlo as mc
from liepc_guidance.tools.dispersion import Dispersion, draw

SPEC = Dispersion()


def test_a_draw_depends_only_on_seed_scenario_and_run():
    a = draw(SPEC, 7, "route_sharp", 3)
    # Other draws in between (another order of the runs, another process) change nothing.
    for run in (5, 0, 2):
        draw(SPEC, 7, "route_sharp", run)
    assert draw(SPEC, 7, "route_sharp", 3) == a
    assert draw(SPEC, 8, "route_sharp", 3) != a
    assert draw(SPEC, 7, "route_sharp", 4) != a
    assert draw(SPEC, 7, "figure8", 3) != a
    with pytest.raises(ValueError, match="must be >= 0"):
        draw(SPEC, -1, "route_sharp", 0)


def test_draws_stay_within_their_spread():
    draws = [draw(SPEC, 1, "loiter_outside", i) for i in range(300)]
    speeds = np.array([math.hypot(*d.wind) for d in draws])
    lags = np.array([d.lag_factor for d in draws])
    assert speeds.max() <= SPEC.wind_max and speeds.min() >= 0.0
    assert speeds.mean() == pytest.approx(SPEC.wind_max / 2, rel=0.15)  # uniform speed
    assert lags.min() >= 1 - SPEC.lag_uncertainty and lags.max() <= 1 + SPEC.lag_uncertainty
    offsets = np.array([d.offset for d in draws])
    assert offsets[:, 0].std() == pytest.approx(SPEC.position_sigma, rel=0.15)
    assert {d.turbulence_severity for d in draws} == set(SPEC.turbulence_severities)
    assert len({d.noise_seed for d in draws}) == len(draws)


def test_a_draw_disperses_the_plant_but_tells_the_controller_the_nominal_lag():
    base = scenarios.select(["route_sharp_wind"])[0]
    d = draw(SPEC, 1, base.name, 0)
    s = d.apply(base, SPEC)
    assert s.nominal_lag == base.bank_tau == scenarios.BANK_LAG
    assert s.lag == pytest.approx(scenarios.BANK_LAG * d.lag_factor)
    assert s.wind == d.wind and s.noise_seed == d.noise_seed
    assert s.initial[0] == base.initial[0] + d.offset[0]
    plant = s.plant(scenarios.best_config(s.model).params)
    assert plant.bank_tau == s.lag and plant.noise_position == SPEC.noise_position
    config = s.configure(scenarios.best_config(s.model), knows_lag=True)
    assert config.bank_lag == scenarios.BANK_LAG  # told the nominal lag, not the drawn one
    calm = scenarios.select(["route_sharp"])[0]  # no lag of its own: the benchmark's nominal
    assert d.apply(calm, SPEC).nominal_lag == scenarios.BANK_LAG


def test_bad_spreads_are_rejected():
    with pytest.raises(ValueError, match="lag_uncertainty"):
        Dispersion(lag_uncertainty=1.0)
    with pytest.raises(ValueError, match=">= 0"):
        Dispersion(wind_max=-1.0)
    with pytest.raises(ValueError, match="turbulence"):
        Dispersion(turbulence_severities=(9,))


@settings(max_examples=200, deadline=None)
@given(st.lists(st.floats(-1e6, 1e6), min_size=1, max_size=40), st.floats(0, 100))
def test_percentile_is_numpys_linear_percentile(values, q):
    assert mc.percentile(values, q) == pytest.approx(np.percentile(values, q), rel=1e-9,
                                                     abs=1e-6)


def test_percentile_with_failed_runs():
    runs = [1.0, 2.0, 3.0, 4.0, math.inf]
    assert mc.percentile(runs, 50) == 3.0
    assert mc.percentile(runs, 75) == 4.0  # rank 3 exactly: the 4th value
    assert mc.percentile(runs, 95) == math.inf  # between 4 and a failure
    assert mc.percentile(runs, 0) == 1.0
    s = mc.summarize(runs)
    assert (s["p50"], s["max"], s["runs"], s["failed"]) == (3.0, math.inf, 5, 1)
    assert math.isnan(mc.percentile([], 50))
    with pytest.raises(ValueError):
        mc.percentile(runs, 101)


def _tiny(jobs, seed=3):
    selected = scenarios.select(["waypoint_single", "loiter_tight_centre"])
    controllers = [c for c in scenarios.CONTROLLERS if c.key in ("liepc_best", "l1")]
    return mc.run_campaign(selected, controllers, 2, seed, Dispersion(), jobs, False)


@pytest.fixture(scope="module")
def serial():
    return _tiny(1)


def test_parallel_campaign_equals_serial(serial):
    parallel = _tiny(2)
    assert parallel["runs"] == serial["runs"]
    assert len(parallel["cpu_per_process_s"]) >= 1


def test_campaign_is_reproducible_from_its_seed(serial):
    runs = serial["runs"]["waypoint_single"]["liepc_best"]
    assert len(runs) == 2 and runs[0] != runs[1]  # two different draws
    assert runs[0]["waypoints_missed"] == 0.0 and runs[0]["violations"] == 0.0
    assert set(runs[0]) >= {"finish_s", "bank_reversals", "bank_at_limit_pct"}
    loiter = serial["runs"]["loiter_tight_centre"]["l1"][0]
    assert {"capture_s", "xt_rms_m", "bank_tv_deg_s"} <= set(loiter)
    assert _tiny(1, seed=4)["runs"] != serial["runs"]


def test_summary_markdown_and_plots(serial, tmp_path):
    summary = mc.summary_table(serial["runs"])
    cell = summary["waypoint_single"]["finish_s"]["l1"]
    finishes = [r["finish_s"] for r in serial["runs"]["waypoint_single"]["l1"]]
    assert cell["max"] == max(finishes) and cell["p50"] == pytest.approx(np.mean(finishes))
    assert "capture_s" not in summary["waypoint_single"]  # not a loiter
    paths = mc.plot_cdfs(serial["runs"], tmp_path)
    assert [p.name for p in paths] == ["mc_kinematic_waypoint_single.png",
                                       "mc_kinematic_loiter_tight_centre.png"]
    assert all(p.stat().st_size > 1000 for p in paths)
    result = {"meta": {"runs": 2, "seed": 3, "jobs": 1, "wall_s": 1.0, "cpu_s": 1.0,
                       "load_average_1min": 0.0, "dispersion": vars(SPEC) | {},
                       "controllers": {"liepc_best": "", "l1": ""}, "scenarios": {}},
              "plants": {"kinematic": {"summary": summary}}}
    text = mc.markdown(result)
    assert "### waypoint_single" in text and "| finish s |" in text


def test_cli_rejects_a_campaign_without_runs(capsys):
    with pytest.raises(SystemExit) as exc:
        bench.main(["--monte-carlo", "0"])
    assert exc.value.code == 2
    assert "--monte-carlo" in capsys.readouterr().err


def test_a_jsbsim_campaign_is_reproducible_and_turbulent():
    selected = scenarios.select(["waypoint_single"])
    best = [c for c in scenarios.CONTROLLERS if c.key == "liepc_best"]
    spec = Dispersion(turbulence_severities=(3,))
    a = mc.run_campaign(selected, best, 1, 5, spec, 1, False, "jsbsim:c172x")
    b = mc.run_campaign(selected, best, 1, 5, spec, 1, False, "jsbsim:c172x")
    assert a["runs"] == b["runs"]
    calm = mc.run_campaign(selected, best, 1, 5, Dispersion(turbulence_severities=(0,)), 1,
                           False, "jsbsim:c172x")
    assert calm["runs"] != a["runs"]  # the draw's turbulence reaches the JSBSim plant
