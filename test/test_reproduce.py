"""liepc-reproduce: every paper figure and the metrics files are written."""

import json

from liepc_guidance.tools import reproduce

PNG = b"\x89PNG\r\n\x1a\n"


def test_reproduce_writes_figures_and_results(tmp_path):
    assert reproduce.main(["--out", str(tmp_path), "--loiter-duration", "30"]) == 0
    pngs = sorted(tmp_path.glob("*.png"))
    assert len(pngs) == 25
    for p in pngs:
        data = p.read_bytes()
        assert data.startswith(PNG) and len(data) > 5000, p.name
    results = json.loads((tmp_path / "results.json").read_text())
    assert set(results) >= {"loiter_constant_h", "loiter_adaptive_h", "climb_3d", "mission",
                            "route_variable_range", "h_study_0.7", "c_study_0.024"}
    climb = results["climb_3d"]
    assert climb["completed"] and climb["waypoints_reached"] == 2
    assert climb["max_gamma_deg"] <= 5.0 + 1e-9
    assert climb["max_bank_deg"] <= 80.0 + 1e-9
    assert results["route_variable_range"]["waypoints_reached"] == 3
    # The adaptive controller (I) captures the loiter no later than the constant one (II).
    assert (results["loiter_adaptive_h"]["capture_time_s"]
            <= results["loiter_constant_h"]["capture_time_s"])
    md = (tmp_path / "results.md").read_text()
    assert "| 3D climb to (1000, 1000, 1000) |" in md


def test_reproduce_rejects_bad_duration(tmp_path, capsys):
    import pytest

    with pytest.raises(SystemExit) as exc:
        reproduce.main(["--out", str(tmp_path), "--loiter-duration", "-1"])
    assert exc.value.code == 2
    assert "--loiter-duration" in capsys.readouterr().err
