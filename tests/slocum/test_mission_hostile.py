"""Hostile values in Slocum missions (issue 23): numbers beyond a double, u_mission_param values
that cannot be flown to (set by the mission: a load error; set by a backseat: refused in
flight), a dive target above the climb target, unit labels that are not the argument's unit,
and the masterdata editor's range hints."""

import math
import shutil
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).parent))
from glider_plant import CrudePlant, fly  # noqa: E402

from augdrake.cli.main import main as cli_main  # noqa: E402
from augdrake.errors import InputError  # noqa: E402
from augdrake.slocum.engine import SlocumEngine  # noqa: E402
from augdrake.slocum.masterdata import read_masterdata  # noqa: E402
from augdrake.slocum.mission import ddmm_to_deg, load_mission, parse_mission  # noqa: E402

REPO = Path(__file__).resolve().parents[2]
BB = REPO / "missions" / "buzzards_bay"


@pytest.fixture
def card(tmp_path):
    shutil.copytree(BB / "missions", tmp_path / "missions")
    shutil.copytree(BB / "mafiles", tmp_path / "mafiles")
    return tmp_path


def edit(path: Path, old: str, new: str) -> int:
    """Replace ``old`` by ``new`` in the file; the 1-based line it is on."""
    text = path.read_text()
    assert old in text
    path.write_text(text.replace(old, new, 1))
    return text[:text.index(old)].count("\n") + 1


MI = "missions/bb_yo.mi"


@pytest.mark.parametrize("rel, old, bad, field", [
    ("mafiles/surfac20.ma", "c_pitch_value(X)  0.4538", "c_pitch_value(X) 1e999", "c_pitch_value"),
    ("missions/bb_yo.mi", "wait_time(s)         300", "wait_time(s) 1e400", "wait_time"),
    ("missions/bb_yo.mi", "b_arg: start_when(enum)       0\n\nbehavior: yo",
     "b_arg: utm_zd(X) -1e400\n\nbehavior: yo", "utm_zd"),
    ("mafiles/goto_l20.ma", "-7041.6877  4133.3483", "4130.601e40000  4133.3483", None),
])
def test_numbers_beyond_a_double_are_one_line_errors(card, capsys, rel, old, bad, field):
    line = edit(card / rel, old, bad)
    with pytest.raises(InputError) as ei:
        load_mission(card / MI)
    e = ei.value
    assert (Path(e.file).name, e.line, e.field) == (Path(rel).name, line, field)
    token = next(t for t in bad.split() if "e" in t and t[-1].isdigit())
    assert f"value '{token}' is beyond the range of a number" in e.message
    assert cli_main(["mission", "check", str(card / MI), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert f"{Path(rel).name}:{line}: error: " in err and "Traceback" not in err


GOTO_WPT = """sensor: u_mission_param_a(X) {x}
behavior: abend
    b_arg: overdepth(m) 30
behavior: goto_wpt
    b_arg: stop_when(enum) 7
    b_arg: when_wpt_dist(m) 20
    b_arg: wpt_units(enum) 2
    b_arg: wpt_x(X) 1000000
    b_arg: wpt_y(X) 4132.5
behavior: yo
    b_arg: args_from_file(enum) 20
behavior: prepare_to_dive
    b_arg: wait_time(s) 60
"""


def test_a_mission_param_the_mission_sets_is_checked_like_the_literal(card, capsys):
    """u_mission_param_a 1e308 as a goto_wpt longitude passed 'mission check' and crashed
    'simulate' in deg_to_ddmm: now an error at the sensor line naming the parameter and the
    argument that refers to it, in mission check and in scenario check."""
    p = card / "missions" / "g.mi"
    p.write_text(GOTO_WPT.format(x="1e308"))
    m = parse_mission(p)
    assert [(d.line, d.field) for d in m.errors] == [(1, "u_mission_param_a")]
    assert "beyond +-180" in m.errors[0].message and "goto_wpt_2 wpt_x" in m.errors[0].message
    assert cli_main(["mission", "check", str(p), "--quiet"]) == 2
    # the same parameter holding a real longitude loads, and the reference stays live
    p.write_text(GOTO_WPT.format(x="-7040.9"))
    m = load_mission(p)
    assert m.behaviors[1].args["wpt_x"].ref == "u_mission_param_a"
    # in a scenario too (scenario check exit 2)
    shutil.copy(REPO / "missions" / "default.yaml", card / "s.yaml")
    shutil.copytree(BB, card / "buzzards_bay")
    edit(card / "buzzards_bay" / MI, "behavior: goto_list",
         "behavior: goto_wpt\n    b_arg: wpt_units(enum) 2\n    b_arg: wpt_x(X) 1000000\n"
         "    b_arg: wpt_y(X) 4132.5\nsensor: u_mission_param_a(X) 1e308\n"
         "behavior: goto_list")
    capsys.readouterr()
    assert cli_main(["scenario", "check", str(card / "s.yaml")]) == 2
    assert "u_mission_param_a: longitude 1e+308" in capsys.readouterr().err


def test_a_backseat_target_that_cannot_be_flown_to_is_refused_in_flight(card):
    """The backseat sets the goto_wpt longitude to 1e308 (a finite number $SW passes): the
    glider logs the refusal once and keeps steering to the last good target."""
    p = card / "missions" / "g.mi"
    p.write_text(GOTO_WPT.format(x="-7040.9"))
    eng = SlocumEngine(load_mission(p), origin_latlon=(41.53, -70.69))
    plant = CrudePlant(41.53, -70.69, water_depth=40.0)
    events, rows = fly(eng, plant, 600, record=["m_dist_to_wpt", "c_wpt_lon"])
    good_lon = rows[-1]["c_wpt_lon"]
    assert ddmm_to_deg(good_lon) == pytest.approx(ddmm_to_deg(-7040.9), abs=1e-6)
    eng.put("u_mission_param_a", 1e308)
    more, rows2 = fly(eng, plant, 600, record=["m_dist_to_wpt", "c_wpt_lon"])
    refused = [t for _, t in more if "target rejected" in t]
    assert len(refused) == 1 and "longitude 1e+308" in refused[0]
    assert "keeping the previous target" in refused[0]
    assert eng.running and all(r["c_wpt_lon"] == good_lon for r in rows2)
    d = [r["m_dist_to_wpt"] for r in rows2]
    assert all(math.isfinite(x) for x in d) and d[-1] < d[0]     # still closing on it
    # a good value again is taken at once
    eng.put("u_mission_param_a", -7041.5)
    fly(eng, plant, 60)
    assert ddmm_to_deg(eng.s["c_wpt_lon"]) == pytest.approx(ddmm_to_deg(-7041.5), abs=1e-6)


def test_dive_target_above_the_surface_warns(card):
    """d_target_depth -11 flew 437 inflections at 0.1 m in 30 min without a word: the yo
    inflects in place (spec 11.5); the firmware flies it, so a warning, and a note that the
    vendor's editor would not take it (masterdata line 6469: min 3)."""
    line = edit(card / "mafiles" / "yo20.ma", "d_target_depth(m)          11",
                "d_target_depth(m)         -11")
    m = parse_mission(card / MI)
    assert not m.errors
    w = [d for d in m.warnings if d.field == "d_target_depth"]
    assert len(w) == 1 and w[0].line == line and "inflects in place" in w[0].message
    assert "-11 m (above the surface)" in w[0].message
    notes = [d for d in m.diagnostics if d.level == "info" and d.field == "d_target_depth"]
    assert len(notes) == 1 and "masterdata line 6469" in notes[0].message
    assert "3 .. 1000" in notes[0].message
    # a dive target equal to the climb target is the same fault
    edit(card / "mafiles" / "yo20.ma", "d_target_depth(m)         -11", "d_target_depth(m) 2")
    ws = parse_mission(card / MI).warnings
    assert [d.field for d in ws] == ["d_target_depth", "d_target_altitude"]
    # and a 2 m dive never reaches u_alt_min_depth, so its altitude target cannot act
    assert "u_alt_min_depth" in ws[1].message


def test_unit_label_that_is_not_the_arguments_unit_is_refused(card):
    """d_target_depth(ft) 36 flew to 36 m: the firmware ignores labels (spec 3.5), so augdrake
    does not convert either; it refuses, giving the value in metres."""
    line = edit(card / "mafiles" / "yo20.ma", "d_target_depth(m)          11",
                "d_target_depth(ft)         36")
    with pytest.raises(InputError) as ei:
        load_mission(card / MI)
    e = ei.value
    assert (Path(e.file).name, e.line, e.field) == ("yo20.ma", line, "d_target_depth")
    assert "'(ft)' is not d_target_depth's unit (m)" in e.message and "write 10.9728" in e.message
    # --lenient: a warning, and the value flies as the glider would read it (36 m)
    m = parse_mission(card / MI, lenient=True)
    yo = next(b for b in m.behaviors if b.name == "yo")
    assert not m.errors and yo.args["d_target_depth"].value == 36.0
    # synonyms of the table's unit and labels that say nothing checkable are fine
    edit(card / "mafiles" / "yo20.ma", "d_target_depth(ft)         36",
         "d_target_depth(meters)     11")
    edit(card / "missions" / "bb_yo.mi", "wait_time(s)         300", "wait_time(seconds) 300")
    edit(card / "mafiles" / "yo20.ma", "d_pitch_value(X)", "d_pitch_value(rad)")
    assert not parse_mission(card / MI).errors
    # another dimension: no conversion offered
    edit(card / "missions" / "bb_yo.mi", "wait_time(seconds) 300", "wait_time(m) 300")
    (e,) = parse_mission(card / MI).errors
    assert e.field == "wait_time" and "m is not a time" in e.message


def test_sensor_unit_label_checked_too(card):
    line = edit(card / "missions" / "bb_yo.mi", "sensor: u_use_current_correction(nodim) 1",
                "sensor: u_use_current_correction(nodim) 1\nsensor: u_alt_min_depth(ft) 6")
    (e,) = parse_mission(card / MI).errors
    assert (e.line, e.field) == (line + 1, "u_alt_min_depth") and "1.8288 m" in e.message


def test_masterdata_range_hints_are_read(tmp_path):
    """Numeric '#! min/max' hints become the table's hint range; the editor's symbolic bounds
    (minPitch) are not numbers and are left out."""
    p = tmp_path / "masterdata"
    p.write_text("behavior: yo\n"
                 "    b_arg: d_target_depth(m)     12   #! min = 3.0; max = 1000.0\n"
                 "    b_arg: d_pitch_value(X) -0.4538  #! min = -maxPitch; max = -minPitch\n"
                 "    b_arg: d_speed_min(m/s) -100.0   #! simple = False; min = -100.0; max = 0.3\n"
                 "    b_arg: c_target_depth(m) 3   # min = 3.0 is only a comment here\n")
    yo = read_masterdata(p).behaviors["yo"]
    assert (yo["d_target_depth"].hint_min, yo["d_target_depth"].hint_max) == (3.0, 1000.0)
    assert (yo["d_pitch_value"].hint_min, yo["d_pitch_value"].hint_max) == (None, None)
    assert (yo["d_speed_min"].hint_min, yo["d_speed_min"].hint_max) == (-100.0, 0.3)
    assert yo["c_target_depth"].hint_min is None


UTC_SURFACE = """behavior: abend
    b_arg: overdepth(m) 30
behavior: surface
    b_arg: start_when(enum) 13
    b_arg: when_utc_timestamp(dtime) {ts}
    b_arg: when_secs(sec) 0
    b_arg: end_action(enum) 0
behavior: set_heading
    b_arg: use_heading(enum) 2
    b_arg: heading_value(X) 1.0
behavior: yo
    b_arg: args_from_file(enum) 20
behavior: prepare_to_dive
    b_arg: wait_time(s) 60
"""


@pytest.mark.parametrize("ts, why", [("2113011200", "month 13"), ("0", "month 00"),
                                     ("2102301200", "day 30"), ("1e300", "10 digits")])
def test_when_utc_timestamp_must_be_a_date(card, ts, why):
    """yymmddhhmm (masterdata line 6347): a month 13 or a 1e300 crashed the engine when the
    surface behavior checked its start code; now a load error at the line."""
    p = card / "missions" / "u.mi"
    p.write_text(UTC_SURFACE.format(ts=ts))
    (e,) = parse_mission(p).errors
    assert (e.line, e.field) == (5, "when_utc_timestamp") and why in e.message
    p.write_text(UTC_SURFACE.format(ts="2104101500"))
    assert not parse_mission(p).errors


def test_a_backseat_utc_timestamp_that_is_no_date_is_ignored_in_flight(card):
    """Profile bsd: the timestamp comes from u_mission_param_a, set in flight to a number that
    is no date: one event, the surface behavior never fires, the mission flies on."""
    p = card / "missions" / "u.mi"
    p.write_text(UTC_SURFACE.format(ts="1000000"))
    eng = SlocumEngine(load_mission(p, profile="bsd"), origin_latlon=(41.53, -70.69))
    plant = CrudePlant(41.53, -70.69, water_depth=40.0)
    eng.put("u_mission_param_a", 9999999999.0)
    events, rows = fly(eng, plant, 900, record=["m_depth"])
    bad = [t for _, t in events if "is not a yymmddhhmm" in t]
    assert len(bad) == 1 and "surface_2" in bad[0]
    assert eng.running and max(r["true_depth"] for r in rows) > 5.0     # yoing, not surfacing


def test_lmc_targets_off_the_planet_are_load_errors(card):
    """goto_wpt wpt_units 0 (LMC metres): a 1e300 m target is no place on Earth (the same bound
    the engine applies to a backseat's value); 10,000 km is legal, if far."""
    p = card / "missions" / "g.mi"
    p.write_text(GOTO_WPT.replace("sensor: u_mission_param_a(X) {x}\n", "")
                 .replace("wpt_units(enum) 2", "wpt_units(enum) 0")
                 .replace("wpt_x(X) 1000000", "wpt_x(X) 1e300"))
    (e,) = parse_mission(p).errors
    assert (e.line, e.field) == (7, "wpt_x") and "farther than 2e+07 m" in e.message
    p.write_text(p.read_text().replace("wpt_x(X) 1e300", "wpt_x(X) 999999"))
    assert not parse_mission(p).errors
