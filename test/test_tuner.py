"""liepc-tune: the search improves on a bad start; outputs are usable; bad input is refused."""

import yaml
from rclpy.parameter import Parameter

from liepc_guidance.ros.params import GUIDANCE_PARAMETERS, settings_from
from liepc_guidance.tools import tuner
from liepc_guidance.tools.scenarios import Scenario
from liepc_guidance.tools.tuner.evaluation import Evaluator
from liepc_guidance.tools.tuner.objective import Settings, mean_cost
from liepc_guidance.tools.tuner.search import latin_hypercube, search
from liepc_guidance.tools.tuner.space import candidate_from_params, node_parameters, paper_candidate

WEIGHTS = {"time": 1.0, "cross_track": 1.0, "effort": 0.0, "activity": 0.25}
TINY = Scenario("tiny_route", "three waypoints on the route reference",
                {"legs": [{"type": "waypoints", "reference": "route",
                           "waypoints": [[3000, 0, 0], [3000, 2500, 0], [0, 2500, 0]]}]},
                "3d", (0.0, 0.0, 0.0, 0.0, 0.0), 60.0, "route")
SETTINGS = Settings(model="3d", adaptive="off", control_rate=20.0)


def test_search_beats_a_deliberately_bad_start():
    with Evaluator([TINY], SETTINGS, jobs=1, progress=False) as ev:
        base = ev.map(["paper"])[0]
        bad = dict(paper_candidate("3d"), h=0.12)  # far too short a prediction
        result = search(ev, bad, ["h"], base, WEIGHTS, samples=3, budget=7, seed=0)
        paper_h = ev.map([dict(bad, h=0.5)])[0]
    known_better = mean_cost(paper_h, base, WEIGHTS)
    assert result.start_cost > 2.0 * known_better  # the start really is bad
    assert result.best_cost <= known_better  # at least as good as the paper's h = 0.5 s
    assert result.best["h"] > 0.3
    assert result.evaluations <= 7
    # The paper's own configuration scores 1 against itself by construction.
    assert mean_cost(base, base, WEIGHTS) == 1.0


def test_latin_hypercube_fills_every_stratum():
    import numpy as np
    pts = latin_hypercube(8, 3, np.random.default_rng(2))
    assert pts.shape == (8, 3)
    for d in range(3):
        assert sorted((pts[:, d] * 8).astype(int).tolist()) == list(range(8))


def test_cli_writes_a_params_file_the_node_accepts(tmp_path, capsys):
    out = tmp_path / "tune"
    code = tuner.main(["--scenarios", "waypoint_single", "--holdout", "waypoints_three",
                       "--params", "h,r_bank", "--budget", "3", "--samples", "1",
                       "--landscape", "2x2", "--jobs", "1", "--control-rate", "20",
                       "--no-progress", "--out", str(out)])
    assert code == 0
    assert "held out waypoints_three" in capsys.readouterr().out
    assert (out / "landscape.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    doc = yaml.safe_load((out / "guidance_tuned.yaml").read_text())
    params = doc["/**"]["ros__parameters"]
    report = yaml.safe_load((out / "tune_report.json").read_text())
    assert params["h"] == round(report["best"]["h"], 6)
    assert len(params["q_coeff"]) == 5 and len(params["r_diag"]) == 2
    # The file maps onto the node's parameters without error.
    values = {s.name: (None if isinstance(s.value, Parameter.Type) else s.value)
              for s in GUIDANCE_PARAMETERS}
    unknown = set(params) - set(values)
    assert not unknown, f"tuner writes parameters the node does not declare: {unknown}"
    values.update(params)
    settings = settings_from(values)
    assert settings.config.h == params["h"]
    assert settings.config.weights.r_diag[0] == params["r_diag"][0]


def test_cli_refuses_bad_input_with_a_message(tmp_path, capsys):
    base = ["--out", str(tmp_path), "--no-progress", "--jobs", "1"]
    assert tuner.main(base + ["--params", "h,warp_factor"]) == 2
    assert "warp_factor" in capsys.readouterr().err
    assert tuner.main(base + ["--scenarios", "no_such_scenario"]) == 2
    assert "no_such_scenario" in capsys.readouterr().err
    assert tuner.main(base + ["--model", "planar", "--params", "c_gamma"]) == 2
    assert "planar" in capsys.readouterr().err
    assert tuner.main(base + ["--w-time", "0", "--w-cross-track", "0", "--w-activity",
                              "0"]) == 2
    assert tuner.main(base + ["--landscape", "big"]) == 2
    assert "--landscape" in capsys.readouterr().err


def test_evaluate_reads_the_shipped_params_file(repo_root, capsys, tmp_path):
    code = tuner.main(["--evaluate", str(repo_root / "config/guidance.yaml"), "--scenarios",
                       "waypoint_single", "--jobs", "1", "--no-progress",
                       "--control-rate", "20"])
    assert code == 0
    out = capsys.readouterr().out
    assert "waypoint_single" in out and "mean cost" in out
    bad = tmp_path / "bad.yaml"
    bad.write_text("just: a mapping\n")
    assert tuner.main(["--evaluate", str(bad), "--no-progress"]) == 2
    assert "not a ROS 2 parameters file" in capsys.readouterr().err


def test_candidate_round_trips_through_node_parameters():
    cand = dict(paper_candidate("3d"), h=0.8, c_psi=0.3, c_gamma=2.0, r_bank=0.5,
                r_gamma=3.0, q_z=4.0, adaptive=False)
    params = node_parameters(cand, "3d", False, True, include_loiter_h=False)
    back = candidate_from_params(params, "3d")
    for key in ("h", "c_psi", "c_gamma", "r_bank", "r_gamma", "q_z"):
        assert back[key] == cand[key]
