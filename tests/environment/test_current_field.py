"""Current config (strict YAML, relative paths), layer composition, schedules."""
import math
import shutil

import numpy as np
import pytest

from augdrake.config import from_dict, loads_yaml
from augdrake.environment import tidal as T
from augdrake.environment.currents import (CurrentConfig, UniformCurrent, load_current_config,
                                           make_current_source)
from augdrake.errors import InputError
from augdrake.geo import LocalFrame

FRAME = LocalFrame(41.52, -70.67)
START = "2021-04-10T14:52:00Z"


def _cfg(text, name="scenario.yaml"):
    return from_dict(CurrentConfig, loads_yaml(text, name), file=name)


def test_yaml_with_relative_paths(tmp_path, test_data, tide_table):
    (tmp_path / "tides").mkdir()
    shutil.copy(tide_table, tmp_path / "tides" / "t.csv")
    shutil.copy(test_data / "currents" / "kolumbo" / "ocean_current_avg_dive_a_mean.csv",
                tmp_path / "kol.csv")
    y = tmp_path / "current.yaml"
    y.write_text("""current:
  layers:
    - {type: uniform, speed_mps: 0.10, toward_deg: 270, name: mean}
    - {type: profile, file: kol.csv, format: legacy}
    - {type: tide_events, file: tides/t.csv, flood_toward_deg: 255, ebb_toward_deg: 69,
       shape: cosine, ratio: {depth_m: [0, 20, 40], value: [1.0, 0.8, 0.5]}}
    - {type: gauss_markov, tau_s: 1800, sigma_mps: [0.03, 0.03, 0.0], seed: 7}
""")
    cfg = load_current_config(y, section="current")
    assert cfg.layers[2].file == tmp_path / "tides" / "t.csv"
    field = make_current_source(cfg, FRAME, START)
    t, d = 1234.0, 30.0
    total = field.velocity_ned(t, 10.0, -5.0, d)
    parts = [L.source.velocity_ned(t, 10.0, -5.0, d) for L in field.layers]
    assert total == pytest.approx(tuple(sum(p[i] for p in parts) for i in range(3)))
    assert parts[0] == pytest.approx((0.0, -0.10, 0.0), abs=1e-12)
    # ratio 0.65 at 30 m applied to the tide
    tide = field.layers[2].source
    u = tide.speed_major(t)
    assert math.hypot(*parts[2][:2]) == pytest.approx(abs(u) * 0.65)
    # per-vehicle streams differ, shared layers would not
    other = make_current_source(cfg, FRAME, START, stream=1)
    assert other.layers[3].source.velocity_ned(t, 0, 0, 0) != parts[3]


@pytest.mark.parametrize("text,msg,line", [
    ("layers:\n  - {type: uniform, speed_mps: 0.1}\n", "speed_mps and toward_deg", 2),
    # the line of the key the error names (tau_s), not of its layer
    ("layers:\n  - type: uniform\n    speed_mps: 0.1\n    toward_deg: 3\n    tau_s: 5\n",
     "not a key of a uniform layer", 5),
    ("layers:\n  - {type: tide_events, file: x.csv}\n", "flood_toward_deg", 2),
    ("layers:\n  - {type: wind, file: x.csv}\n", "must be one of", 2),
    ("layers:\n  - {type: gauss_markov, tau_s: 10, sigma_mps: [0.1, 0.1], seed: 1}\n",
     "sigma_mps", 2),
    ("layers:\n  - {type: uniform, north_mps: 0.1, colour: red}\n", "unknown key", 2),
])
def test_strict_config_errors(text, msg, line):
    with pytest.raises(InputError, match=msg) as e:
        _cfg(text)
    assert e.value.file == "scenario.yaml" and e.value.line == line


def test_start_outside_event_table_fails_at_build(tide_table):
    cfg = _cfg(f"""layers:
  - {{type: tide_events, file: {tide_table},
     flood_toward_deg: 255, ebb_toward_deg: 69}}
""")
    with pytest.raises(InputError, match="outside the event table"):
        make_current_source(cfg, FRAME, "2024-06-01T00:00:00Z")


def test_harmonic_layer_uses_station_directions(test_data):
    cfg = _cfg(f"""layers:
  - {{type: tide_harmonic, file: {test_data}/tidal/harmonic_current_stations.yaml,
     station: ACT1616_1}}
""")
    field = make_current_source(cfg, FRAME, "2021-04-10T00:00:00Z")
    # 22:54 UTC: max flood 2.20 kn toward 35 deg
    vn, ve, vd = field.velocity_ned(22 * 3600 + 54 * 60, 0, 0, 3)
    assert math.hypot(vn, ve) == pytest.approx(2.20 * T.KNOT, abs=0.004)
    assert math.degrees(math.atan2(ve, vn)) == pytest.approx(35.0)
    vn, ve, _ = field.velocity_ned(16 * 3600 + 30 * 60, 0, 0, 3)
    assert math.degrees(math.atan2(ve, vn)) % 360 == pytest.approx(225.0)
    with pytest.raises(InputError, match="no station 'NOPE'"):
        make_current_source(_cfg(f"""layers:
  - {{type: tide_harmonic, file: {test_data}/tidal/harmonic_current_stations.yaml,
     station: NOPE}}
"""), FRAME, START)


def test_schedules_from_config_and_api():
    cfg = _cfg("""layers:
  - type: uniform
    north_mps: 0.2
    name: jet
    schedule:
      - {t_s: 100, gain: 0}
      - {t_s: 200, gain: 1, ramp_s: 100}
  - {type: uniform, east_mps: 0.1, up_mps: 0.01, name: drift}
""")
    f = make_current_source(cfg, FRAME, START)
    assert f.velocity_ned(50, 0, 0, 0) == pytest.approx((0.2, 0.1, -0.01))
    assert f.velocity_ned(150, 0, 0, 0) == pytest.approx((0.0, 0.1, -0.01))
    assert f.velocity_ned(250, 0, 0, 0) == pytest.approx((0.1, 0.1, -0.01))
    assert f.velocity_ned(400, 0, 0, 0) == pytest.approx((0.2, 0.1, -0.01))
    f.set_gain("drift", 500.0, 0.0)
    assert f.velocity_ned(600, 0, 0, 0) == pytest.approx((0.2, 0.0, 0.0))
    f.add_layer("gust", UniformCurrent(0.0, 0.5), on_at_s=700.0)
    assert f.velocity_ned(650, 0, 0, 0) == pytest.approx((0.2, 0.0, 0.0))
    assert f.velocity_ned(750, 0, 0, 0) == pytest.approx((0.2, 0.5, 0.0))
    with pytest.raises(KeyError):
        f.set_gain("nope", 0, 0)


def test_plot_current_writes_png(tmp_path, tide_table):
    from augdrake.environment.current_plots import plot_current, sample_current
    cfg = _cfg(f"""layers:
  - {{type: tide_events, file: {tide_table},
     flood_toward_deg: 255, ebb_toward_deg: 69}}
  - {{type: profile, depth_m: [0, 50], east_mps: [0.1, 0.0], north_mps: [0.0, 0.0]}}
""")
    f = make_current_source(cfg, FRAME, START)
    out = plot_current(f, FRAME, START, tmp_path / "c.png", at_latlon=(41.53, -70.66), days=1)
    assert out.stat().st_size > 10_000
    ts, vn, ve, vd = sample_current(f, T.parse_utc(START), 0.0, 2.0, 0.0, 0.0, 0.0, 600.0)
    assert len(ts) == 13
    assert (vn[0], ve[0]) == pytest.approx(f.velocity_ned(0.0, 0, 0, 0)[:2])


def test_vectorised_lookup_matches_scalar():
    f = make_current_source(_cfg("""layers:
  - {type: profile, depth_m: [0, 50], east_mps: [0.1, 0.0], north_mps: [0.0, 0.2]}
"""), FRAME, START)
    d = np.linspace(0, 80, 9)
    out = f.velocity_ned_array(10.0, 0.0, 0.0, d)
    assert out.shape == (9, 3)
    for k, x in enumerate(d):
        assert tuple(out[k]) == f.velocity_ned(10.0, 0.0, 0.0, float(x))
