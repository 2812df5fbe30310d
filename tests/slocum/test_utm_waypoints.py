"""UTM waypoints (wpt_units 1, spec 6.3): UTM -> lat/lon -> LMC through pyproj, zone from
utm_zd and Slocum's band byte utm_zc (the letter's index from A = 0, T = 19)."""

import math
import shutil
import sys
from pathlib import Path

import pytest
from pyproj import Transformer

sys.path.insert(0, str(Path(__file__).parent))
from glider_plant import CrudePlant, fly  # noqa: E402

from augdrake.cli.main import main as cli_main  # noqa: E402
from augdrake.geo import check_utm, utm_band_letter, utm_to_latlon  # noqa: E402
from augdrake.slocum.engine import SlocumEngine  # noqa: E402
from augdrake.slocum.mission import deg_to_ddmm, load_mission, parse_mission  # noqa: E402

REPO = Path(__file__).resolve().parents[2]
WH = REPO / "missions" / "woods_hole"
TO_UTM19N = Transformer.from_crs("EPSG:4326", "EPSG:32619", always_xy=True)
# Literal UTM waypoints need northings below 1,000,000 m (larger b_arg values are
# u_mission_param references, spec 7): near the equator, zone 19 band N (index 13).
LAT0, LON0 = 4.00, -70.68
BOX = [(4.0027, -70.6800), (4.0027, -70.6773), (4.0000, -70.6773)]


def card(tmp_path, waypoint_args: str, extra: str = ""):
    for d in ("mafiles", "config"):
        shutil.copytree(WH / d, tmp_path / d)
    (tmp_path / "missions").mkdir(exist_ok=True)
    p = tmp_path / "missions" / "u.mi"
    p.write_text(f"""behavior: abend
    b_arg: overdepth(m) 30
    b_arg: overtime(s) 20000
behavior: surface
    b_arg: start_when(enum) 3
    b_arg: end_action(enum) 0
    b_arg: gps_wait_time(s) 60
behavior: goto_list
    b_arg: num_legs_to_run(nodim) -2
    b_arg: initial_wpt(enum) 0
    b_arg: list_when_wpt_dist(m) 20
    b_arg: num_waypoints(nodim) {len(BOX)}
{extra}{waypoint_args}behavior: yo
    b_arg: args_from_file(enum) 10
behavior: prepare_to_dive
    b_arg: wait_time(s) 60
""")
    return p


def utm_args(box=BOX):
    out = ""
    out = "    b_arg: utm_zc(byte) 13\n"                 # band N
    for n, (lat, lon) in enumerate(box):
        e, nn = TO_UTM19N.transform(lon, lat)
        out += (f"    b_arg: wpt_units_{n}(enum) 1\n    b_arg: wpt_x_{n}(m) {e:.3f}\n"
                f"    b_arg: wpt_y_{n}(m) {nn:.3f}\n")
    return out


def ddmm_args(box=BOX):
    out = ""
    for n, (lat, lon) in enumerate(box):
        out += (f"    b_arg: wpt_units_{n}(enum) 2\n    b_arg: wpt_x_{n}(lon) "
                f"{deg_to_ddmm(lon):.6f}\n    b_arg: wpt_y_{n}(lat) {deg_to_ddmm(lat):.6f}\n")
    return out


def test_band_byte_and_conversion():
    assert utm_band_letter(19) == "T" and utm_band_letter(13) == "N"
    assert utm_band_letter(8) is None and utm_band_letter(14) is None   # no I, no O
    assert check_utm(19, 19) is None and "zone" in check_utm(0, 19)
    lat, lon = 41.5227, -70.6764
    e, n = TO_UTM19N.transform(lon, lat)
    got = utm_to_latlon(19, 19, e, n)
    assert got == pytest.approx((lat, lon), abs=1e-9)
    # southern band (H = 7): false northing; zone 33H near Cape Town
    e, n = Transformer.from_crs("EPSG:4326", "EPSG:32733", always_xy=True).transform(18.4, -34.0)
    assert utm_to_latlon(33, 7, e, n) == pytest.approx((-34.0, 18.4), abs=1e-9)


def test_utm_box_flies_like_the_same_box_in_ddmm(tmp_path):
    """The engine turns each UTM waypoint into the same LMC point as its DDMM twin (< 1 cm:
    the twins differ only by the files' printed digits), and the mission reaches all three."""
    mu = load_mission(card(tmp_path / "u", utm_args()))
    md = load_mission(card(tmp_path / "d", ddmm_args()))
    wu = mu.behaviors[2].waypoints
    assert [w.units for w in wu] == [1, 1, 1] and wu[0].utm_zd == 19 and wu[0].utm_zc == 13
    eu = SlocumEngine(mu, origin_latlon=(LAT0, LON0))
    ed = SlocumEngine(md, origin_latlon=(LAT0, LON0))
    for eng in (eu, ed):
        eng.step(0.0, CrudePlant(LAT0, LON0).sensors())      # the LMC frame starts here
    for a, b in zip(wu, md.behaviors[2].waypoints):
        (xu, yu), (xd, yd) = eu.waypoint_lmc(a), ed.waypoint_lmc(b)
        assert abs(xu - xd) < 0.01 and abs(yu - yd) < 0.01
    assert 150 < eu.waypoint_lmc(wu[0])[1] < 400            # ~300 m north of the start
    events, _ = fly(eu, CrudePlant(LAT0, LON0, water_depth=20.0), 9000)
    hits = [e for _, e in events if "reached waypoint" in e]
    assert [h.split("reached waypoint ")[1][0] for h in hits[:3]] == ["0", "1", "2"], hits


def test_mission_check_prints_the_zone_and_flags_bad_utm(tmp_path, capsys):
    p = card(tmp_path / "ok", utm_args())
    assert cli_main(["mission", "check", str(p)]) == 0
    assert "UTM 19N" in capsys.readouterr().out
    bad = card(tmp_path / "band", utm_args().replace("utm_zc(byte) 13", "utm_zc(byte) 8"))
    m = parse_mission(bad)
    err = [d for d in m.errors if d.field == "utm_zc"]
    assert err and err[0].line == 13 and "not a UTM latitude band" in err[0].message
    far = card(tmp_path / "far", utm_args().replace("wpt_x_1(m) ", "wpt_x_1(m) 9"))
    m = parse_mission(far)
    assert any(d.field == "wpt_x_1" and "outside a zone" in d.message for d in m.errors)
    # band P (15) is 8-16 N: the 4 N box is outside it -> a warning, still usable
    wrong = card(tmp_path / "wrong", utm_args().replace("utm_zc(byte) 13", "utm_zc(byte) 15"))
    m = parse_mission(wrong)
    assert not m.errors and any("outside band P" in d.message for d in m.warnings)
    # a mid-latitude northing cannot be a literal: the error says how to give it
    e, n = TO_UTM19N.transform(-70.68, 41.52)
    big = card(tmp_path / "big", utm_args().replace("wpt_y_0(m) ", "wpt_y_0(m) 4")
               .replace("utm_zc(byte) 13", "utm_zc(byte) 19"))
    m = parse_mission(big, profile="bsd")
    assert any(d.field == "wpt_y_0" and "u_mission_param" in d.message and
               "goto_wpt" in d.message for d in m.errors)
    # release 10.5 has no u_mission_param sensors: there the northing is a plain number
    m = parse_mission(big)
    assert not [d for d in m.errors if d.field == "wpt_y_0"]
    assert m.behaviors[2].waypoints[0].y > 4e6


def test_goto_wpt_in_utm_through_mission_params(tmp_path):
    """At mid latitudes a UTM northing is > 1e6, so it reaches goto_wpt through
    u_mission_param references (here set by sensor: lines, as a backseat driver would);
    the glider flies to the point in zone 19T."""
    for d in ("mafiles", "config"):
        shutil.copytree(WH / d, tmp_path / d)
    (tmp_path / "missions").mkdir()
    lat, lon = 41.5227, -70.6764                      # 300 m N and 300 m E of the start
    e, n = TO_UTM19N.transform(lon, lat)
    p = tmp_path / "missions" / "g.mi"
    p.write_text(f"""sensor: u_mission_param_a(X) {e:.3f}
sensor: u_mission_param_b(X) {n:.3f}
behavior: abend
    b_arg: overdepth(m) 30
behavior: goto_wpt
    b_arg: stop_when(enum) 7
    b_arg: when_wpt_dist(m) 20
    b_arg: wpt_units(enum) 1
    b_arg: wpt_x(m) 1000000
    b_arg: wpt_y(m) 1000001
behavior: yo
    b_arg: args_from_file(enum) 10
behavior: prepare_to_dive
    b_arg: wait_time(s) 60
""")
    eng = SlocumEngine(load_mission(p), origin_latlon=(41.52, -70.68))
    events, rows = fly(eng, CrudePlant(41.52, -70.68, water_depth=20.0), 4000,
                       record=["m_dist_to_wpt"])
    d = [r["m_dist_to_wpt"] for r in rows if r["m_dist_to_wpt"] > 0]
    target = eng.latlon_to_lmc(lat, lon)
    assert 380.0 < d[0] < 470.0 and math.hypot(*target) == pytest.approx(d[0], abs=10.0)
    assert d[-1] < 25.0                                      # arrived (stop_when 7)
