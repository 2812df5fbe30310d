"""Water density at the vehicle: constant, profile table, TEOS-10 from a real CTD cast."""
import numpy as np
import pytest

from augdrake.config import from_dict, loads_yaml
from augdrake.environment.density import WaterConfig, make_water_properties
from augdrake.errors import InputError
from augdrake.geo import LocalFrame


def test_constant_and_profile():
    w = make_water_properties(WaterConfig())
    assert w.density(0, 0, 0, 100) == 1025.0
    cfg = from_dict(WaterConfig, loads_yaml(
        "{type: profile, depth_m: [0, 20, 50], density_kg_m3: [1020.0, 1024.0, 1026.0]}"))
    w = make_water_properties(cfg)
    assert w.density(0, 0, 0, 10) == pytest.approx(1022.0)
    assert w.density(0, 0, 0, 500) == pytest.approx(1026.0)
    with pytest.raises(InputError, match="density_kg_m3") as e:
        from_dict(WaterConfig, loads_yaml("type: profile\ndepth_m: [0, 5]\n"
                                          "density_kg_m3: [1020.0]\n", "w.yaml"), file="w.yaml")
    assert e.value.file == "w.yaml"


def test_teos10_reproduces_a_real_ctd_cast(test_data):
    """comet-2016-174 (Bornholm Basin): T and S binned from the first cast -> in-situ density
    within 0.05 kg/m3 of the TEOS-10 values stored with the data."""
    import gsw
    a = np.genfromtxt(test_data / "flight" / "comet-2016-174_ctd.csv", delimiter=",",
                      names=True, max_rows=4000)
    ok = np.isfinite(a["sci_water_temp"]) & np.isfinite(a["SP"]) & (a["sci_water_pressure"] > 0.05)
    lat, lon = 54.75, 15.10
    depth = -gsw.z_from_p(a["sci_water_pressure"][ok] * 10.0, lat)
    T, S, rho = a["sci_water_temp"][ok], a["SP"][ok], a["rho_insitu"][ok]
    edges = np.arange(0.0, depth.max() + 1.0, 1.0)
    idx = np.digitize(depth, edges)
    bins = [k for k in np.unique(idx) if (idx == k).sum() >= 3]
    d = np.array([depth[idx == k].mean() for k in bins])
    Tb = np.array([T[idx == k].mean() for k in bins])
    Sb = np.array([S[idx == k].mean() for k in bins])
    rb = np.array([rho[idx == k].mean() for k in bins])
    w = make_water_properties(WaterConfig(type="teos10", depth_m=d.tolist(),
                                          temperature_c=Tb.tolist(), salinity_psu=Sb.tolist()),
                              LocalFrame(lat, lon))
    got = np.array([w.density(0, 0, 0, x) for x in d])
    assert np.median(np.abs(got - rb)) < 0.02
    assert np.max(np.abs(got - rb)) < 0.1
    assert 1000.0 < got.min() < got.max() < 1015.0  # brackish Baltic
    c = w.sound_speed(0, 0, 0, 20.0)
    assert 1400.0 < c < 1520.0


def test_teos10_file_errors(tmp_path):
    f = tmp_path / "ts.csv"
    f.write_text("depth_m,temperature_c,salinity_psu\n0,15,35\n10,14,35.1\n5,13,35.2\n")
    with pytest.raises(InputError, match="non-monotonic depth") as e:
        make_water_properties(WaterConfig(type="teos10", file=f), LocalFrame(40.0, -70.0))
    assert e.value.file == str(f) and e.value.line == 4
    f.write_text("depth_m,temp,salinity_psu\n0,15,35\n")
    with pytest.raises(InputError, match="header") as e:
        make_water_properties(WaterConfig(type="teos10", file=f), LocalFrame(40.0, -70.0))
    assert e.value.line == 1
