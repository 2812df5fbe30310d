"""Harmonic tidal-current predictions: regression values, independent references, bad input."""
import math

import numpy as np
import pytest

from augdrake.environment import tidal as T
from augdrake.errors import InputError

START = "2021-04-10T00:00:00Z"
# README "Regression values" (30 days from 2021-04-10 in 6 min steps), knots
REGRESSION = {"ACT1616_1": (2.44, -2.20), "ACT3401_1": (4.07, -5.35), "PUG1616_31": (3.67, -4.41),
              "PCT0031_1": (2.12, -2.75), "ACT4996_1": (1.31, -1.17), "ACT8926_1": (0.97, -1.11)}


@pytest.fixture(scope="module")
def stations_file(test_data):
    return test_data / "tidal" / "harmonic_current_stations.yaml"


@pytest.fixture(scope="module")
def times():
    t0 = T.parse_utc(START)
    return t0 + np.arange(0, 30 * 86400 + 1, 360.0)


def _series(st, ts):
    return np.array([st.speed_major(float(t)) for t in ts])


@pytest.mark.parametrize("nodal", ["file", "auto", "computed"])
def test_regression_extremes(stations_file, times, nodal):
    stations = T.load_harmonic_stations(stations_file, nodal="file" if nodal == "file" else
                                        "computed")
    for sid, (hi, lo) in REGRESSION.items():
        st = stations[sid]
        st.nodal = nodal
        u = _series(st, times) / T.KNOT
        # 'file' is XTide's own astronomy: exact to the printed digits; our astronomy differs
        # by < 0.4 deg per constituent
        tol = 0.006 if nodal != "computed" else 0.08
        assert u.max() == pytest.approx(hi, abs=tol), sid
        assert u.min() == pytest.approx(lo, abs=tol), sid


def test_pollock_rip_peaks_on_2021_04_10(stations_file):
    st = T.load_harmonic_stations(stations_file)["ACT1616_1"]
    t0 = T.parse_utc(START)
    ts = t0 + np.arange(0, 86400, 360.0)
    u = _series(st, ts) / T.KNOT
    assert T.iso_utc(ts[np.argmax(u)]) == "2021-04-10T22:54:00Z"
    assert T.iso_utc(ts[np.argmin(u)]) == "2021-04-10T16:30:00Z"
    assert u.max() == pytest.approx(2.20, abs=0.006)
    assert u.min() == pytest.approx(-1.73, abs=0.006)


def _utide_sum(st, ts):
    """The same constants reconstructed by utide (independent astronomy and nodal model)."""
    from utide import reconstruct
    from utide._ut_constants import constit_index_dict, ut_constants
    from utide.utilities import Bunch
    # utide names NOS M1 'NO1' and 2MK3 (same frequency as M2+O1) 'MO3'; its SA is the
    # Doodson Sa (h - p1) where NOS uses h: shift that phase by the solar perigee p1.
    alias = {"M1": "NO1", "2MK3": "MO3"}
    names = [alias.get(c.name, c.name) for c in st.constituents]
    lind = np.array([constit_index_dict[n] for n in names])
    p1 = T.astronomical_arguments(float(ts[0]))["p1"]
    g = np.array([c.phase_gmt_deg - (p1 if c.name == "SA" else 0.0) for c in st.constituents])
    coef = Bunch(name=np.array(names), A=np.array([c.amplitude for c in st.constituents]), g=g,
                 mean=0.0, slope=0.0,
                 aux=Bunch(reftime=738000.0, lind=lind, frq=ut_constants.const.freq[lind],
                           lat=st.latitude,
                           opt=Bunch(twodim=False, nodsatlint=0, nodsatnone=0, gwchlint=0,
                                     gwchnone=0, prefilt=[], notrend=True, nodiagn=True)))
    return reconstruct((ts * 1e9).astype("datetime64[ns]"), coef, verbose=False).h


@pytest.mark.slow
def test_every_station_agrees_with_utide(stations_file, times):
    stations = T.load_harmonic_stations(stations_file)
    for sid, st in stations.items():
        mine = _series(st, times)
        S = _utide_sum(st, times)
        if st.units == "knots^2":
            # compare the harmonic sums: the signed square root amplifies any difference
            # without bound near slack
            ours = np.array([st.harmonic_sum(float(t)) for t in times])
            assert np.sqrt(np.mean((ours - S) ** 2)) < 0.02 * np.abs(S).max(), sid
            S = np.sign(S) * np.sqrt(np.abs(S))
        ref = (S + st.mean) * T.KNOT
        rms = np.sqrt(np.mean((mine - ref) ** 2))
        if st.units == "knots":
            assert rms < 0.01, (sid, rms)
        ours_sl = T.find_slacks(st.speed_major, times[0], times[-1])
        ref_sl = T.find_slacks(lambda t: float(np.interp(t, times, ref)), times[0], times[-1])
        # slacks where the current crosses zero decisively (> 1 cm/s per 10 min on both
        # sides) must match within 5 min; a grazing near-zero minimum may appear in one and not
        # the other
        for ts_ in ours_sl:
            slope = abs(st.speed_major(ts_ + 300) - st.speed_major(ts_ - 300))
            inside = times[0] + 600 < ts_ < times[-1] - 600  # a window edge cuts crossings
            if slope > 0.01 and inside:
                assert min(abs(np.array(ref_sl) - ts_)) < 300.0, (sid, T.iso_utc(ts_))


def test_computed_astronomy_reproduces_xtide_tables(stations_file, times):
    """Our astronomy against XTide's own per-year arguments on the same constants."""
    a = T.load_harmonic_stations(stations_file, nodal="file")
    b = T.load_harmonic_stations(stations_file, nodal="computed")
    for sid in a:
        ua, ub = _series(a[sid], times), _series(b[sid], times)
        if a[sid].units == "knots":
            assert np.sqrt(np.mean((ua - ub) ** 2)) < 0.01, sid
        sa = T.find_slacks(a[sid].speed_major, times[0], times[-1])
        sb = T.find_slacks(b[sid].speed_major, times[0], times[-1])
        assert len(sa) == len(sb), sid
        assert max(abs(np.array(sa) - np.array(sb))) < 300.0, sid


def test_m2_only_flood_time_against_utide(stations_file):
    st = T.load_harmonic_stations(stations_file)["ACT1616_1"]
    m2 = [c for c in st.constituents if c.name == "M2"]
    one = T.HarmonicStation(id="m2", name="m2", constituents=m2, mean=0.0, units="knots",
                            flood_deg=35, ebb_deg=215, latitude=st.latitude,
                            longitude=st.longitude, depth_m=None)
    ts = T.parse_utc("2021-06-01T00:00:00Z") + np.arange(0, 13 * 3600, 30.0)
    ours = ts[np.argmax([one.harmonic_sum(float(t)) for t in ts])]
    ref = ts[np.argmax(_utide_sum(one, ts))]
    assert abs(ours - ref) <= 120.0


def test_hydraulic_station_is_signed_square_root(stations_file):
    st = T.load_harmonic_stations(stations_file)["ACT3401_1"]
    assert st.units == "knots^2"
    for t in T.parse_utc(START) + np.arange(0, 86400, 3571.0):
        s = st.harmonic_sum(float(t))
        assert st.speed_major(float(t)) == pytest.approx(
            (st.mean + math.copysign(math.sqrt(abs(s)), s)) * T.KNOT)


def test_predict_series_vectors(stations_file):
    st = T.load_harmonic_stations(stations_file)["ACT1616_1"]
    rows = T.predict_series(st, START, hours=25, step_min=30)
    assert len(rows) == 51 and rows[0]["time"] == "2021-04-10T00:00:00Z"
    for r in rows:
        u = r["speed_major_m_s"]
        d = math.radians(35 if u >= 0 else 225)
        assert r["north_m_s"] == pytest.approx(abs(u) * math.cos(d))
        assert r["east_m_s"] == pytest.approx(abs(u) * math.sin(d))
    assert any(r["speed_major_m_s"] > 0 for r in rows) and any(r["speed_major_m_s"] < 0
                                                               for r in rows)


def test_bad_station_files(tmp_path, stations_file):
    text = stations_file.read_text()
    bad = tmp_path / "bad.yaml"
    bad.write_text(text.replace('["LDA2", 0.0130', '["XX9", 0.0130', 1))
    with pytest.raises(InputError, match="unknown constituent 'XX9'") as e:
        T.load_harmonic_stations(bad)
    assert e.value.file == str(bad) and e.value.line is not None
    assert 'XX9' in bad.read_text().splitlines()[e.value.line - 1]
    bad.write_text(text.replace('["M2", 1.8180, 177.40, 322.32, 28.9841042]',
                                '["M2", 1.8180, 177.40, 322.32, 28.0]', 1))
    with pytest.raises(InputError, match="speed"):
        T.load_harmonic_stations(bad)
    st = T.load_harmonic_stations(stations_file, nodal="file")["ACT1616_1"]
    with pytest.raises(InputError, match="year 2040 outside"):
        st.speed_major(T.parse_utc("2040-03-01T00:00:00Z"))
    with pytest.raises(InputError, match="UTC designator"):
        T.parse_utc("2021-04-10T00:00:00")


def test_reference_events_and_subordinate_offsets(stations_file):
    ref = T.load_harmonic_stations(stations_file)["ACT1616_1"]
    subs = T.load_subordinate_stations(stations_file)
    assert len(subs) == 10
    t0 = T.parse_utc(START)
    ev = T.harmonic_events(ref.speed_major, t0, t0 + 86400.0)
    peak = next(e for e in ev if e.kind == "flood" and e.t > t0 + 20 * 3600)
    assert abs(peak.t - T.parse_utc("2021-04-10T22:56:00Z")) < 120.0  # 1-min grid max 22:56
    assert peak.v / T.KNOT == pytest.approx(2.20, abs=0.005)
    for e in ev:
        if e.kind == "slack":
            assert abs(ref.speed_major(e.t)) < 1e-3
    nob = subs["ACT1821_1"]  # Nobska Point: floods +1:45 and x1.2, flood begins +2:13
    sev = nob.events(ref, t0, t0 + 86400.0)
    sp = next(e for e in sev if e.kind == "flood" and abs(e.t - peak.t - 6300.0) < 1.0)
    assert sp.v == pytest.approx(1.2 * peak.v)
    rising = [e for e in ev if e.kind == "slack" and ref.speed_major(e.t + 60) > 0]
    assert any(abs(s.t - rising[0].t - 7980.0) < 1.0 for s in sev if s.kind == "slack")


def test_subordinate_station_as_a_current_layer(stations_file):
    from augdrake.environment.currents import CurrentConfig, LayerConfig, make_current_source
    from augdrake.geo import LocalFrame
    cfg = CurrentConfig(layers=[LayerConfig(type="tide_harmonic", file=stations_file,
                                            station="ACT1826_1", horizon_days=3)])
    f = make_current_source(cfg, LocalFrame(41.48, -70.61), START)
    tide = f.layers[0].source
    dirs = set()
    for t in np.arange(0.0, 2 * 86400.0, 1800.0):
        vn, ve, _ = f.velocity_ned(t, 0, 0, 2)
        if math.hypot(vn, ve) > 0.05:
            dirs.add(round(math.degrees(math.atan2(ve, vn)) % 360))
    assert dirs == {59, 241}  # West Chop flood / ebb directions
    assert tide.speed_major(0.0) != 0.0
    with pytest.raises(InputError, match="outside the event table"):
        f.velocity_ned(5 * 86400.0, 0, 0, 2)


def test_no_step_at_new_year(stations_file):
    st = T.load_harmonic_stations(stations_file, nodal="file")["ACT1616_1"]
    ny = T.parse_utc("2022-01-01T00:00:00Z")
    ts = ny + np.arange(-7200.0, 7200.0, 10.0)
    u = np.array([st.speed_major(float(t)) for t in ts])
    # the largest 10 s change is the tide's own slope (< 2 mm/s per 10 s here), no jump
    assert np.abs(np.diff(u)).max() < 2e-3


def test_predict_station_json_rows(stations_file):
    import json
    rows = T.predict_station(stations_file, "ACT1616_1", START, hours=24, step_min=6)
    u = [r["speed_major_m_s"] / T.KNOT for r in rows]
    assert max(u) == pytest.approx(2.20, abs=0.006)
    assert json.loads(json.dumps(rows))[0].keys() == {"time", "speed_major_m_s", "east_m_s",
                                                      "north_m_s"}
    sub = T.predict_station(stations_file, "ACT1821_1", START, hours=24, step_min=6)
    assert max(r["speed_major_m_s"] for r in sub) / T.KNOT == pytest.approx(1.2 * 2.20, abs=0.02)
    with pytest.raises(InputError, match="no station 'X'"):
        T.predict_station(stations_file, "X", START, 1, 6)


def test_a_run_longer_than_the_prediction_horizon_is_an_error_before_it_starts(stations_file):
    from augdrake.environment.currents import (CurrentConfig, LayerConfig, check_time_coverage,
                                               make_current_source)
    from augdrake.geo import LocalFrame
    cfg = CurrentConfig(layers=[LayerConfig(type="tide_harmonic", file=stations_file,
                                            station="ACT1826_1", horizon_days=3)])
    epoch = T.parse_utc(START)
    f = make_current_source(cfg, LocalFrame(41.48, -70.61), START)
    check_time_coverage(f, epoch, 2.5 * 86400.0)
    with pytest.raises(InputError, match="ends after .* horizon_days") as e:
        check_time_coverage(f, epoch, 5 * 86400.0)
    assert e.value.field == "duration_s"
    # A batch run starting elsewhere predicts its own window from its own start.
    check_time_coverage(f, epoch + 30 * 86400.0, 2.5 * 86400.0, built_epoch_unix=epoch)
    with pytest.raises(InputError, match="ends after"):
        check_time_coverage(f, epoch + 30 * 86400.0, 5 * 86400.0, built_epoch_unix=epoch)


@pytest.mark.parametrize("row,field", [
    ('["M2", abc, 177.40, 322.32, 28.9841042]', "M2.amplitude"),
    ('["M2", 1.8180, 177.40, .nan, 28.9841042]', "M2.greenwich_phase"),
    ('["M2", 1.8180, 177.40, "322", 28.9841042]', "M2.greenwich_phase"),
])
def test_non_numeric_constituent_values_are_named(tmp_path, stations_file, row, field):
    bad = tmp_path / "bad.yaml"
    lines = stations_file.read_text().splitlines(keepends=True)
    ln = next(i for i, s in enumerate(lines) if '["M2", 1.8180, 177.40, 322.32' in s)
    lines[ln] = lines[ln].replace('["M2", 1.8180, 177.40, 322.32, 28.9841042]', row)
    bad.write_text("".join(lines))
    with pytest.raises(InputError, match="expected a finite number") as e:
        T.load_harmonic_stations(bad)
    assert e.value.line == ln + 1 and e.value.field.endswith(field)


def _with_r2(stations_file, tmp_path):
    """The stations file with an R2 term at Pollock Rip and R2's yearly tables (T2's numbers
    stand in: the mechanism is under test, not R2's astronomy, which augdrake does not have)."""
    text = stations_file.read_text()
    text = text.replace('      - ["LDA2", 0.0130, 190.80, 338.08, 29.4556253]\n',
                        '      - ["LDA2", 0.0130, 190.80, 338.08, 29.4556253]\n'
                        '      - ["R2", 0.0100, 10.0, 20.0, 30.0410667]\n', 1)
    t2 = text[text.index("    T2:\n"):]
    t2 = "".join(t2.splitlines(keepends=True)[:4])
    text = text.replace("  constituents:\n    J1:\n", "  constituents:\n" +
                        t2.replace("    T2:", "    R2:").replace("29.9589333", "30.0410667") +
                        "    J1:\n", 1)
    p = tmp_path / "r2.yaml"
    p.write_text(text)
    return p


def test_auto_takes_constituents_the_file_tables_cover(stations_file, tmp_path):
    p = _with_r2(stations_file, tmp_path)
    with pytest.raises(InputError, match="unknown constituent 'R2'"):
        T.load_harmonic_stations(p, nodal="computed")
    st = T.load_harmonic_stations(p, nodal="auto")["ACT1616_1"]
    base = T.load_harmonic_stations(stations_file, nodal="auto")["ACT1616_1"]
    t = T.parse_utc("2021-04-10T12:00:00Z")
    # R2 at 0.01 kn amplitude: the prediction moves by at most that, and does move.
    assert 0.0 < abs(st.speed_major(t) - base.speed_major(t)) <= 0.0101 * T.KNOT
    with pytest.raises(InputError, match=r"constituent R2 has no computed astronomy, and the "
                                         r"file's astronomical_arguments cover 2014\.\.2030, "
                                         r"not 2040"):
        st.speed_major(T.parse_utc("2040-03-01T00:00:00Z"))


def test_one_bad_station_does_not_block_the_others(stations_file, tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text(stations_file.read_text().replace('["LDA2", 0.0130', '["XX9", 0.0130', 1))
    with pytest.raises(InputError, match="unknown constituent 'XX9'"):
        T.predict_station(bad, "ACT1616_1", START, 1.0, 60.0)       # the bad one
    got = T.predict_station(bad, "ACT3401_1", START, 1.0, 60.0)     # another: unaffected
    assert got == T.predict_station(stations_file, "ACT3401_1", START, 1.0, 60.0)
    with pytest.raises(InputError, match="no station 'NOPE'"):
        T.predict_station(bad, "NOPE", START, 1.0, 60.0)


def test_a_short_yearly_table_is_named(stations_file, tmp_path):
    bad = tmp_path / "bad.yaml"
    lines = stations_file.read_text().splitlines(keepends=True)
    k = next(i for i, s in enumerate(lines) if s.startswith("    LDA2:"))
    lines[k + 3] = "      f: [1.0, 1.0]\n"
    bad.write_text("".join(lines))
    with pytest.raises(InputError, match=r"f must list one value per year \(17\)") as e:
        T.load_harmonic_stations(bad, nodal="auto")
    assert e.value.field == "astronomical_arguments.constituents.LDA2.f" and e.value.line == k + 1


def test_a_run_past_the_nodal_file_tables_is_refused_before_it_starts(stations_file):
    """nodal: file answers for the tables' years only (2014-2030): scenario check must say so,
    not the run 600 s after it starts."""
    from augdrake.environment.currents import (CurrentConfig, LayerConfig, check_time_coverage,
                                               make_current_source)
    from augdrake.geo import LocalFrame

    def field(nodal):
        cfg = CurrentConfig(layers=[LayerConfig(type="tide_harmonic", file=stations_file,
                                                station="ACT1616_1", nodal=nodal, name="pr")])
        return make_current_source(cfg, LocalFrame(41.5, -70.6), "2030-12-31T12:00:00Z")
    t0 = T.parse_utc("2030-12-31T12:00:00Z")
    check_time_coverage(field("file"), t0, 12 * 3600.0)          # ends at the tables' end
    with pytest.raises(InputError, match=r"ends after the data of current layer 'pr' "
                                         r"\(2014-01-01T00:00:00Z \.\. 2031-01-01T00:00:00Z") as e:
        check_time_coverage(field("file"), t0, 86400.0)
    assert "nodal: computed" in e.value.message
    check_time_coverage(field("auto"), t0, 86400.0)     # the astronomy goes on past the tables
    check_time_coverage(field("computed"), t0, 86400.0)


def test_new_year_blend_is_smooth(stations_file):
    """The blend's weight has zero slope where it starts and ends: the second difference of the
    current stays at the tide's own curvature across the whole +-1 h window's edges."""
    st = T.load_harmonic_stations(stations_file, nodal="file")["ACT1616_1"]
    ny = T.parse_utc("2022-01-01T00:00:00Z")
    ts = ny + np.arange(-5400.0, 5400.0, 60.0)
    u = np.array([st.speed_major(float(t)) for t in ts])
    d2 = np.abs(np.diff(u, 2))
    far = np.abs(ts[1:-1] - ny) > 3700.0               # outside the blend: the tide alone
    assert d2.max() < 1.5 * d2[far].max() + 1e-6


def test_an_amplitude_no_tide_has_is_an_error(stations_file, tmp_path):
    """An amplitude of 1e300 knots passed as finite and predicted 300-digit speeds."""
    bad = tmp_path / "bad.yaml"
    lines = stations_file.read_text().splitlines(keepends=True)
    ln = next(i for i, s in enumerate(lines) if '["M2", 1.8180, 177.40, 322.32' in s)
    lines[ln] = lines[ln].replace('["M2", 1.8180,', '["M2", 1.0e300,')
    bad.write_text("".join(lines))
    with pytest.raises(InputError, match=r"amplitude 1e\+300 knots is not a tidal current "
                                         r"\(at most 23 knots\)") as e:
        T.load_harmonic_stations(bad)
    assert e.value.line == ln + 1
