"""OG1.0 NetCDF from a dba mission log: variables, units, GPS rows, PHASE, errors."""

import netCDF4
import numpy as np
import pytest

from augdrake.errors import InputError
from augdrake.io.dba import DbaWriter
from augdrake.io.og1 import (PHASE_ASCENT, PHASE_DESCENT, PHASE_INFLEXION, PHASE_PARKING,
                             PHASE_PROPELLED, PHASE_SURFACING, dba_to_og1, glider_phase)

T0 = 1618066320.0            # 2021-04-10 14:52:00 UTC
NAMES = ["m_present_time", "m_mission_start_time", "m_depth", "m_pressure", "m_depth_rate",
         "m_lat", "m_lon", "m_gps_lat", "m_gps_lon", "m_gps_status", "m_heading", "m_pitch",
         "m_roll", "m_tot_num_inflections", "m_thruster_power", "xs_true_lat", "xs_true_lon"]
UNITS = ["timestamp", "timestamp", "m", "bar", "m/s", "lat", "lon", "lat", "lon", "enum",
         "rad", "rad", "rad", "nodim", "watt", "nodim", "nodim"]


def _profile():
    """4 s cycles: 3 at the surface with GPS, a dive to 20 m, an inflection, a climb with the
    thruster on for 3 cycles, and 3 more surface cycles with a new fix."""
    depth = [0.0, 0.0, 0.0] + list(np.arange(2.0, 21.0, 2.0)) + list(np.arange(18.0, 0.0, -2.0)) \
        + [0.0, 0.0, 0.0]
    n = len(depth)
    t = T0 + 4.0 * np.arange(n)
    rate = np.gradient(depth, t)
    infl = np.zeros(n)
    k = int(np.argmax(depth))
    infl[k + 1:] = 1
    thr = np.zeros(n)
    thr[k + 4:k + 7] = 3.5
    rows = []
    for i in range(n):
        at_surface = depth[i] == 0.0
        fix = (3949.2000 if i < 3 else 3949.3000) if at_surface else 3949.2000
        rows.append([t[i], T0, depth[i], depth[i] / 10.0, rate[i],
                     69696969.0 if i == 0 else 3949.2 + 0.001 * i, -7037.2 - 0.001 * i,
                     fix if (at_surface or i > 2) else 69696969.0, -7037.2,
                     0.0 if at_surface else 1.0,
                     np.radians(-10.0 + i), np.radians(-26.0), np.radians(1.0), infl[i],
                     thr[i], 3949.2 + 0.001 * i, -7037.2 - 0.001 * i])
    return np.array(rows), k


def _write(path, rows, names=NAMES, units=UNITS):
    with DbaWriter(path, names, units, mission_name="test.mi", glider="unit_097") as w:
        for r in rows:
            w.write_row(r)
    return path


def test_og1_variables_units_and_attributes(tmp_path):
    rows, k = _profile()
    nc_path = dba_to_og1(_write(tmp_path / "t.dba", rows), platform_name="g1",
                         attrs={"contributor_name": "A. Pilot"})
    assert nc_path.name == "unit_g1_20210410T145200_P.nc"
    with netCDF4.Dataset(nc_path) as nc:
        assert nc.data_model == "NETCDF4" and nc.featureType == "trajectory"
        assert "OG-1.0" in nc.Conventions and nc.id == "unit_g1_20210410T145200_P"
        for a in ("title", "platform", "platform_vocabulary", "rtqc_method", "start_date",
                  "date_created", "contributor_name", "contributor_email"):
            assert getattr(nc, a)
        assert nc.contributor_name == "A. Pilot"
        # the simulated end time (the last row), not the wall clock: reproducible files
        assert nc.date_created == "20210410T145336"            # T0 + 96 s
        np.testing.assert_array_equal(nc["TIME"][:], rows[:, 0])
        np.testing.assert_allclose(nc["DEPTH"][:], rows[:, 2])
        np.testing.assert_allclose(nc["PRES"][:], rows[:, 3] * 10.0, rtol=1e-6)  # bar -> dbar
        lat = nc["LATITUDE"][:]
        assert np.ma.is_masked(lat[0])                              # 69696969: no value yet
        np.testing.assert_allclose(lat[1:], 39.0 + (49.2 + 0.001 * np.arange(1, len(rows))) / 60)
        np.testing.assert_allclose(nc["LONGITUDE"][:], -(70.0 + (37.2 + 0.001 *
                                                                 np.arange(len(rows))) / 60))
        np.testing.assert_allclose(nc["HEADING"][:], np.mod(-10.0 + np.arange(len(rows)), 360),
                                   atol=1e-4)
        np.testing.assert_allclose(nc["PITCH"][:], -26.0, atol=1e-5)
        # A fix counts once, on the cycle it arrives: the first surface fix and the new one
        tg = nc["TIME_GPS"][:]
        got = np.flatnonzero(~np.ma.getmaskarray(tg))
        first_new = int(np.flatnonzero(rows[:, 9] == 0)[3])
        assert got.tolist() == [0, first_new]
        np.testing.assert_allclose(nc["LATITUDE_GPS"][:][got], [39.82, 39 + 49.3 / 60])
        assert nc["TRAJECTORY"][...] == "unit_g1_20210410T145200"
        assert nc["PLATFORM_MODEL"][...] == "Slocum G2"
        assert float(nc["DEPLOYMENT_TIME"][...]) == T0
        np.testing.assert_allclose(float(nc["DEPLOYMENT_LATITUDE"][...]), 39.82)
        assert "LATITUDE_TRUE" in nc.variables
        ph = nc["PHASE"][:]
        assert ph[0] == PHASE_SURFACING and ph[-1] == PHASE_SURFACING
        assert ph[4] == PHASE_DESCENT and ph[k] == PHASE_INFLEXION
        assert set(ph[k + 4:k + 7]) == {PHASE_PROPELLED}
        assert ph[k + 8] == PHASE_ASCENT


def test_phase_rules():
    depth = np.array([0.5, 5.0, 10.0, 10.0, 10.0, 10.0, 10.0, 10.0, 8.0])
    rate = np.array([0.0, 0.2, 0.2, 0.0, 0.0, 0.0, 0.0, 0.0, -0.2])
    infl = np.zeros(9)
    ph = glider_phase(depth, rate, infl, None)
    assert ph.tolist() == [PHASE_SURFACING, PHASE_DESCENT, PHASE_DESCENT] + \
        [PHASE_PARKING] * 5 + [PHASE_ASCENT]


def test_og1_errors_name_the_file_and_field(tmp_path):
    rows, _ = _profile()
    p = _write(tmp_path / "no_time.dba", rows[:, 1:], NAMES[1:], UNITS[1:])
    with pytest.raises(InputError, match="m_present_time") as e:
        dba_to_og1(p)
    assert "no_time.dba" in str(e.value)
    with pytest.raises(InputError, match="cannot read"):
        dba_to_og1(tmp_path / "missing.dba")
    # pressure only: DEPTH from TEOS-10 (gsw) at the glider's latitude
    keep = [i for i, n in enumerate(NAMES) if n != "m_depth"]
    p = _write(tmp_path / "pres_only.dba", rows[:, keep], [NAMES[i] for i in keep],
               [UNITS[i] for i in keep])
    with netCDF4.Dataset(dba_to_og1(p, tmp_path / "p.nc")) as nc:
        d = np.asarray(nc["DEPTH"][:])
        assert np.all(np.abs(d - rows[:, 2]) < 0.01 * rows[:, 2] + 1e-9)  # ~0.7 % less at 39.8 N
        assert d.max() < rows[:, 2].max()              # 20 dbar is a little less than 20 m
    keep = [i for i, n in enumerate(NAMES) if n not in ("m_depth", "m_pressure")]
    p = _write(tmp_path / "no_depth.dba", rows[:, keep], [NAMES[i] for i in keep],
               [UNITS[i] for i in keep])
    with pytest.raises(InputError, match="m_depth"):
        dba_to_og1(p)


def test_og1_cli(tmp_path):
    from augdrake.cli.main import main
    rows, _ = _profile()
    p = _write(tmp_path / "c.dba", rows)
    assert main(["og1", str(p), "-o", str(tmp_path / "x.nc"), "--serial", "unit_097",
                 "--observed", "--attr", "institution=WHOI"]) == 0
    with netCDF4.Dataset(tmp_path / "x.nc") as nc:
        assert nc.institution == "WHOI" and "simulated" not in nc.title
        assert nc["PLATFORM_SERIAL_NUMBER"][...] == "unit_097"
    assert main(["og1", str(p), "--attr", "novalue"]) == 2


def test_read_dba_selected_columns_and_bad_values(tmp_path):
    from augdrake.io.dba import read_dba
    rows, _ = _profile()
    p = _write(tmp_path / "s.dba", rows)
    _, names, units, data = read_dba(p, columns=["m_depth", "nonexistent", "m_present_time"])
    assert names == ["m_depth", "m_present_time"] and units == ["m", "timestamp"]
    np.testing.assert_array_equal(data, rows[:, [2, 0]])
    _, names_all, _, full = read_dba(p)
    assert names_all == NAMES and full.shape == rows.shape
    text = p.read_text().splitlines()
    text[20] = text[20].replace(text[20].split()[3], "abc", 1)
    (tmp_path / "bad.dba").write_text("\n".join(text) + "\n")
    with pytest.raises(InputError, match="'abc' is not a number") as e:
        read_dba(tmp_path / "bad.dba")
    assert "bad.dba:21" in str(e.value)


def test_a_bad_og1_input_does_not_lose_the_run(tmp_path, monkeypatch):
    """The OG1 file is derived at the end: if it cannot be made, the run still writes its
    summary and says why."""
    import json

    import augdrake.io.og1 as og1
    from augdrake.run import run_scenario
    from augdrake.scenario import MISSIONS_DIR, load_scenario

    def broken(path, *a, **k):
        raise InputError("the dba has no m_present_time column (needed for OG1)",
                         file=str(path), field="m_present_time")
    monkeypatch.setattr(og1, "dba_to_og1", broken)
    res = run_scenario(load_scenario(MISSIONS_DIR / "default.yaml"), tmp_path,
                       duration_s=60.0, progress=False, plots=False)
    v = res.summary["vehicles"]["glider1"]
    assert "m_present_time" in v["og1_error"] and "bb_yo.dba" in v["og1_error"]
    assert json.loads((tmp_path / "summary.json").read_text())["vehicles"]["glider1"][
        "og1_error"] == v["og1_error"]
    assert not list((tmp_path / "glider1").glob("*.nc"))


def test_derived_files_that_cannot_be_written_do_not_lose_the_run(tmp_path):
    """A real write failure of the end-of-run files (here a directory where the trajectory
    NetCDF, the OG1 file, a plot and the Meshcat recording go) is a warning in the summary,
    not a lost summary."""
    import json

    from augdrake.io.og1 import og1_id
    from augdrake.io.trajectory import read_trajectory_csv
    from augdrake.run import run_scenario
    from augdrake.scenario import MISSIONS_DIR, load_scenario, start_time

    scn = load_scenario(MISSIONS_DIR / "default.yaml")
    (tmp_path / "glider1_trajectory.nc").mkdir()
    # the mission starts with the run: the OG1 file is named from the scenario's start
    og1_name = og1_id("unit_glider1", start_time(scn.start_utc).timestamp()) + ".nc"
    (tmp_path / "glider1").mkdir()
    (tmp_path / "glider1" / og1_name).mkdir()
    (tmp_path / "glider1_depth.png").mkdir()
    (tmp_path / "run.html").mkdir()

    res = run_scenario(scn, tmp_path, duration_s=20.0, progress=False, plots=True,
                       record_html=tmp_path / "run.html")
    v = res.summary["vehicles"]["glider1"]
    assert v["netcdf_error"] == f"{tmp_path / 'glider1_trajectory.nc'}: Is a directory"
    assert og1_name in v["og1_error"]
    saved = json.loads((tmp_path / "summary.json").read_text())["vehicles"]["glider1"]
    assert saved["netcdf_error"] == v["netcdf_error"] and saved["og1_error"] == v["og1_error"]
    assert len(read_trajectory_csv(tmp_path / "glider1_trajectory.csv")["time"]) > 2
    assert (tmp_path / "glider1_trajectory.nc") not in res.files
    assert not any(p.name == og1_name for p in res.files)    # the directory in its place
    assert not list((tmp_path / "glider1").glob("*.part"))    # no half-written file left
    assert "glider1_depth.png" in res.summary["plots_error"]
    assert "run.html" in res.summary["recording_error"]


# OG1.0 (OG_Format v1.0.0, "Global attributes", "Location variables", "GPS variables",
# "Trajectory name", "Platform information", "Deployment information", "Phase variable"): the
# mandatory global attributes and variables, with the attributes the format gives each.
OG1_GLOBAL = ("title", "platform", "platform_vocabulary", "id", "contributor_name",
              "contributor_email", "contributor_role", "contributor_role_vocabulary",
              "contributing_institutions", "contributing_institutions_role",
              "contributing_institutions_role_vocabulary", "rtqc_method", "start_date",
              "date_created", "featureType", "Conventions")
_T = dict(calendar="gregorian", units="seconds since 1970-01-01T00:00:00Z", _FillValue=-1.0,
          valid_min=1e9, valid_max=4e9)
OG1_SERIES = {
    "TIME": dict(_T, long_name=None, time_vocabulary=None),
    "LONGITUDE": dict(standard_name="longitude", units="degrees_east", _FillValue=-9999.9,
                      valid_min=-180.0, valid_max=180.0, longitude_vocabulary=None),
    "LATITUDE": dict(standard_name="latitude", units="degrees_north", _FillValue=-9999.9,
                     valid_min=-90.0, valid_max=90.0, latitude_vocabulary=None),
    "DEPTH": dict(standard_name="depth", _FillValue=-9999.9, valid_min=0.0, valid_max=10000.0,
                  depth_vocabulary=None),
    "TIME_GPS": dict(_T, long_name=None),
    "LONGITUDE_GPS": dict(standard_name="longitude", units="degrees_east", _FillValue=-9999.9),
    "LATITUDE_GPS": dict(standard_name="latitude", units="degrees_north", _FillValue=-9999.9),
}
OG1_SCALARS = {
    "TRAJECTORY": dict(cf_role="trajectory_id", long_name="trajectory name"),
    "WMO_IDENTIFIER": dict(long_name="wmo id"),
    "PLATFORM_MODEL": dict(long_name="model of the glider", platform_model_vocabulary=None),
    "PLATFORM_SERIAL_NUMBER": dict(long_name="glider serial number"),
    "DEPLOYMENT_TIME": dict(long_name="date of deployment", standard_name="time",
                            calendar="gregorian", units="seconds since 1970-01-01T00:00:00Z"),
    "DEPLOYMENT_LATITUDE": dict(long_name="latitude of deployment"),
    "DEPLOYMENT_LONGITUDE": dict(long_name="longitude of deployment"),
}


def check_og1_file(path):
    """Read an OG1 file with xarray (not the library that wrote it) and hold it to the OG1.0
    lists above; returns the decoded dataset."""
    import re

    import xarray as xr
    stamp = re.compile(r"^\d{8}T\d{6}$")
    with xr.open_dataset(path, decode_cf=False, mask_and_scale=False) as raw:
        g = raw.attrs
        missing = [a for a in OG1_GLOBAL if not str(g.get(a, "")).strip()]
        assert not missing, f"mandatory global attributes missing: {missing}"
        assert g["featureType"] == "trajectory" and "OG-1.0" in g["Conventions"]
        assert stamp.match(g["start_date"]) and stamp.match(g["date_created"])
        serial = str(raw["PLATFORM_SERIAL_NUMBER"].values)
        assert re.fullmatch(rf"{re.escape(serial)}_{g['start_date']}_[RPADM]", g["id"])
        assert path.name == g["id"] + ".nc"
        assert str(raw["TRAJECTORY"].values) == f"{serial}_{g['start_date']}"
        assert raw.sizes["N_MEASUREMENTS"] > 0
        for name, want in OG1_SERIES.items():
            v = raw[name]
            assert v.dims == ("N_MEASUREMENTS",) and v.dtype == np.float64, name
            for key, val in want.items():
                assert key in v.attrs, f"{name}:{key} missing"
                if val is not None:
                    got = v.attrs[key]
                    assert (got == pytest.approx(val) if isinstance(val, float)
                            else got == val), f"{name}:{key} = {got!r}, OG1 says {val!r}"
        for name, want in OG1_SCALARS.items():
            v = raw[name]
            assert v.dims == (), name
            for key, val in want.items():
                assert key in v.attrs and (val is None or v.attrs[key] == val), f"{name}:{key}"
        for name in ("DEPLOYMENT_TIME", "DEPLOYMENT_LATITUDE", "DEPLOYMENT_LONGITUDE"):
            assert raw[name].dtype == np.float64
        ph = raw["PHASE"]
        assert ph.dtype == np.int8 and ph.attrs["_FillValue"] == 0 and ph.attrs["long_name"]
        assert "phase_vocabulary" in ph.attrs and "phase_calculation_method" in ph.attrs
    return xr.open_dataset(path)


def test_og1_file_read_back_by_xarray_meets_the_og1_lists(tmp_path):
    rows, k = _profile()
    path = dba_to_og1(_write(tmp_path / "t.dba", rows), attrs={"institution": "WHOI"})
    # the glider named by the dba header (unit_097 already has the OG1 form)
    assert path.name == "unit_097_20210410T145200_P.nc"
    with check_og1_file(path) as ds:
        np.testing.assert_array_equal(ds["TIME"].values.astype("datetime64[s]").astype(float),
                                      rows[:, 0])
        np.testing.assert_allclose(ds["DEPTH"].values, rows[:, 2])
        assert ds.attrs["institution"] == "WHOI" and str(ds["PLATFORM_NAME"].values) == "unit_097"
        assert int(ds["PHASE"].values[k + 5]) == PHASE_PROPELLED


def test_thruster_float_noise_is_not_propelled():
    """A thruster that never ran leaves round-off in its power state (-6e-23 .. 8e-32 W on the
    demo); that is no running motor, 1 W is."""
    depth = np.full(5, 10.0)
    rate = np.array([0.2, 0.2, -0.2, -0.2, 0.2])
    ph = glider_phase(depth, rate, np.zeros(5), np.array([1e-21, -1.2e-23, 7.8e-32, 1.0, 0.0]))
    assert ph.tolist() == [PHASE_DESCENT, PHASE_DESCENT, PHASE_ASCENT, PHASE_PROPELLED,
                           PHASE_DESCENT]
    from augdrake.physics.actuators import drawn_power_w
    assert [drawn_power_w(p) for p in (-6e-23, 7.8e-32, 2.5e-6, 3.5)] == [0.0, 0.0, 2.5e-6, 3.5]


def test_og1_cli_failure_is_one_line_and_leaves_no_file(tmp_path, capsys):
    from augdrake.cli.main import main
    rows, _ = _profile()
    p = _write(tmp_path / "c.dba", rows)
    (tmp_path / "taken.nc").mkdir()            # the output path is a directory
    assert main(["og1", str(p), "-o", str(tmp_path / "taken.nc")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "taken.nc" in err and "Traceback" not in err
    assert sorted(x.name for x in tmp_path.iterdir()) == ["c.dba", "taken.nc"]


def test_simulate_og1_names_attributes_and_failure(tmp_path, capsys):
    """The demo's OG1 file: the OG1 lists, no "propelled" without a thruster run, the user's
    global attributes from the scenario, the same name as `augdrake og1` of its dba; and a
    simulate that cannot write it exits 1 naming it, with its other outputs written."""
    from augdrake.cli.main import main
    from augdrake.run import run_scenario
    from augdrake.scenario import MISSIONS_DIR, load_scenario

    scn = load_scenario(MISSIONS_DIR / "default.yaml")
    scn.outputs.og1_attributes = {"institution": "WHOI", "project": "augdrake tests"}
    res = run_scenario(scn, tmp_path / "a", duration_s=120.0, progress=False, plots=False)
    nc = [p for p in res.files if p.suffix == ".nc" and p.parent.name == "glider1"]
    assert [p.name for p in nc] == ["unit_glider1_20210410T145200_P.nc"]
    assert res.summary["vehicles"]["glider1"]["thruster_energy_wh"] == 0.0
    with check_og1_file(nc[0]) as ds:
        assert ds.attrs["institution"] == "WHOI" and ds.attrs["project"] == "augdrake tests"
        assert ds.attrs["scenario"] == "default"
        assert PHASE_PROPELLED not in set(ds["PHASE"].values.tolist())
        assert PHASE_DESCENT in set(ds["PHASE"].values.tolist())
    assert main(["og1", str(tmp_path / "a" / "glider1" / "bb_yo.dba"), "-o",
                 str(tmp_path / "cli.nc")]) == 0
    with netCDF4.Dataset(tmp_path / "cli.nc") as cli:
        assert cli.id == nc[0].stem and cli["PLATFORM_NAME"][...] == "glider1"

    out = tmp_path / "b"
    (out / "glider1" / nc[0].name).mkdir(parents=True)
    capsys.readouterr()
    assert main(["simulate", "--duration", "20", "--no-plots", "--out", str(out)]) == 1
    err = capsys.readouterr().err
    assert "no OG1 file" in err and nc[0].name in err and "Traceback" not in err
    assert (out / "summary.json").exists() and (out / "glider1" / "bb_yo.dba").exists()


def test_og1_attributes_in_a_scenario_are_strings_with_a_line(tmp_path, yo_scenario):
    from augdrake.scenario import load_scenario
    text = yo_scenario().replace(
        "outputs: {sample_period_s: 10.0, plots: false, netcdf: false}",
        "outputs:\n  og1_attributes:\n    institution: WHOI\n    wmo_id: 6801706\n")
    p = tmp_path / "s.yaml"
    p.write_text(text)
    with pytest.raises(InputError, match="expected a string") as e:
        load_scenario(p)
    line = text.splitlines().index("    wmo_id: 6801706") + 1
    assert e.value.line == line and "og1_attributes.wmo_id" in str(e.value)
    p.write_text(text.replace("6801706", '"6801706"'))
    assert load_scenario(p).outputs.og1_attributes == {"institution": "WHOI",
                                                       "wmo_id": "6801706"}


def test_all_nan_rows_are_an_error_and_untimed_rows_are_dropped(tmp_path, capsys):
    """og1 on all-NaN data was a traceback (NaN into the file name's time stamp)."""
    from augdrake.cli.main import main
    rows, _ = _profile()
    p = _write(tmp_path / "nan.dba", np.full_like(rows, np.nan))
    assert main(["og1", str(p), "-o", str(tmp_path / "nan.nc")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "nan.dba: m_present_time: no row has a time" in err
    assert not (tmp_path / "nan.nc").exists()
    part = rows.copy()
    part[5:9, :] = np.nan                     # four cycles lost whole: the rest is written
    with netCDF4.Dataset(dba_to_og1(_write(tmp_path / "part.dba", part), tmp_path / "p.nc")) as nc:
        assert len(nc["TIME"][:]) == len(rows) - 4
        assert np.all(np.diff(np.asarray(nc["TIME"][:])) > 0)
