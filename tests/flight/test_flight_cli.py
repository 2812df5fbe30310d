"""augdrake calibrate / validate end to end on a real record (sebastian, the shortest, from the
shared data folder; comet, shipped, for the refusal)."""

import json

import pytest

from augdrake.cli.main import main
from augdrake.vehicles.params import load_vehicle

pytestmark = pytest.mark.slow


def test_calibrate_writes_vehicle_and_validate_reports_json(shared_data, tmp_path, capsys):
    data = str(shared_data / "flight" / "sebastian-2014-204_ctd.csv")
    out = tmp_path / "sebastian.yaml"
    assert main(["calibrate", data, "--out", str(out), "--fit", "Cd0,Vg",
                 "--set", "glider_mass_kg=60", "--plot", str(tmp_path / "plots")]) == 0
    v = load_vehicle(str(out))
    assert v.model == "kinematic" and v.name == "sebastian"
    assert v.flight_model.glider_volume_m3 == pytest.approx(58.68e-3, abs=0.05e-3)
    head = out.read_text().splitlines()[:6]
    assert any(ln.startswith("# fitted on sebastian-2014-204_ctd.csv") and "kg/m^3" in ln
               for ln in head)
    assert any(ln.startswith("# turn: K=") for ln in head)
    assert (tmp_path / "plots" / "vertical_speed_kinematic.png").stat().st_size > 10000
    assert (tmp_path / "plots" / "pitch_kinematic.png").exists()
    capsys.readouterr()
    assert main(["validate", data, "--vehicle", str(out), "--json"]) == 0
    m = json.loads(capsys.readouterr().out)
    for key in ("w_rms_cm_s", "w_rms60_cm_s", "speed_rms_cm_s", "speed_bias_cm_s",
                "pitch_rms_deg"):
        assert key in m
    assert m["speed_rms_cm_s"] is None  # sebastian has no DVL
    assert 0 < m["w_rms60_cm_s"] < 1.0 and m["pitch_rms_deg"] < 2.0
    assert len(m["casts"]) >= 10
    assert m["turn_casts"] >= 10 and 0 <= m["turn_rate_err_dive_deg_s"] < 0.5
    assert 0 < m["heading_rms_deg"] < 30
    assert m["roll_obs_dive_deg"] is not None and m["roll_model_dive_deg"] is None  # kinematic
    assert {c["direction"] for c in m["casts"]} == {1, -1}


def test_calibrate_rejects_unobservable_fit(test_data, tmp_path, capsys):
    data = str(test_data / "flight" / "comet-2016-174_ctd.csv")
    code = main(["calibrate", data, "--out", str(tmp_path / "x.yaml"), "--fit", "mg,Vg"])
    assert code == 2
    assert "ratio" in capsys.readouterr().err
