"""liepc-mission with ground-station files: send (import), --strict, --origin, export, help."""

import json
import math
from pathlib import Path

import numpy as np
import pytest
import yaml

from liepc_guidance.core.mission import parse_mission
from liepc_guidance.ros import mission_cli

PLANS = Path(__file__).parent / "data" / "plans"
WING = ("/**:\n  ros__parameters:\n    speed: 22\n    bank_max_deg: 35\n"
        "    gamma_max_deg: 5.0\n")


@pytest.fixture
def wing(tmp_path) -> Path:
    path = tmp_path / "wing.yaml"
    path.write_text(WING)  # integer speed: parameter files may say 22 for 22.0
    return path


def _document(*argv) -> dict:
    args = mission_cli.build_parser().parse_args(list(argv))
    return yaml.safe_load(mission_cli.document_from_args(args))


def test_send_converts_a_plan_and_lists_what_is_not_flown(wing, capsys):
    doc = _document("send", str(PLANS / "loiters_mission_planner.waypoints"), "--params",
                    str(wing))
    err = capsys.readouterr().err
    assert "warning: 3 item(s) not flown" in err
    assert "item 1 (NAV_TAKEOFF)" in err and "item 8 (NAV_RETURN_TO_LAUNCH)" in err
    mission = parse_mission(doc, 70.0)
    assert mission.origin is not None and len(mission.legs) == 5


def test_strict_and_unflyable_plans_exit_2(wing, capsys):
    assert mission_cli.main(["send", str(PLANS / "circuit_fixed_wing.plan"), "--strict",
                             "--params", str(wing)]) == 2
    assert "--strict: items not flown" in capsys.readouterr().err
    assert mission_cli.main(["send", str(PLANS / "survey_multicopter.plan"), "--params",
                             str(wing)]) == 2
    assert "cannot fly this plan" in capsys.readouterr().err


def test_origin_option_moves_the_frame(wing):
    lat, lon = 47.397742 + 1000 / 111_132.0, 8.545594
    a = parse_mission(_document("send", str(PLANS / "circuit_fixed_wing.plan"), "--params",
                                str(wing)))
    b = parse_mission(_document("send", str(PLANS / "circuit_fixed_wing.plan"), "--params",
                                str(wing), "--origin", str(lat), str(lon), "488"))
    shift = b.legs[0].waypoints[:, 1] - a.legs[0].waypoints[:, 1]
    np.testing.assert_allclose(shift, -1000.0, atol=2.0)


def test_export_writes_a_plan_that_imports_back(wing, tmp_path):
    mission_file = tmp_path / "m.yaml"
    mission_file.write_text("name: m\nlegs:\n  - type: waypoints\n    waypoints: [[600, 0, 100],"
                            " [600, 600, 120]]\n  - type: loiter\n    pattern: circle\n"
                            "    center: [0, 0]\n    radius: 200\n    altitude: 120\n"
                            "    direction: cw\n    turns: 2\n")
    out = tmp_path / "m.plan"
    assert mission_cli.main(["export", str(mission_file), "-o", str(out)]) == 2  # no origin
    assert mission_cli.main(["export", str(mission_file), "--origin", "47.4", "8.5", "500",
                             "-o", str(out), "--params", str(wing)]) == 0
    plan = json.loads(out.read_text())
    assert [i["command"] for i in plan["mission"]["items"]] == [16, 16, 18]
    assert plan["mission"]["items"][2]["params"][2] == 200.0     # clockwise: positive
    assert plan["mission"]["plannedHomePosition"] == [47.4, 8.5, 500.0]
    back = parse_mission(_document("send", str(out), "--params", str(wing)))
    np.testing.assert_allclose(back.legs[0].waypoints, [[600, 0, 100], [600, 600, 120]],
                               atol=1e-3)
    assert back.legs[1].turns == 2 and back.legs[1].direction == "cw"
    assert math.isclose(back.legs[1].altitude, 120.0, abs_tol=1e-3)


def test_help_lists_exit_codes_and_examples(capsys):
    for argv in (["--help"], ["send", "--help"], ["loiter", "--help"]):
        with pytest.raises(SystemExit) as exc:
            mission_cli.main(argv)
        assert exc.value.code == 0
        out = capsys.readouterr().out
        assert "exit codes:" in out and "examples:" in out and "liepc-mission send" in out


@pytest.mark.parametrize("module", ["liepc_guidance.ros.bringup", "liepc_guidance.bags.analysis",
                                    "liepc_guidance.ros.recorder"])
def test_the_other_tools_help_lists_exit_codes_and_examples(module):
    import subprocess
    import sys

    out = subprocess.run([sys.executable, "-m", module, "--help"], capture_output=True,
                         text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    assert "exit codes:" in out.stdout and "examples:" in out.stdout
