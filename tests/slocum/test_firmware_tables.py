"""Firmware tables and profiles (issue 21 section 1): the release-10.5 table derived from the
vendor's masterdata, the masterdata reader on the file as shipped, warnings naming the table,
profiles twr-10.5 / bsd, loadmission files, and every stock 10.5 mission passing
``mission check``.

Tests that need the vendor files use the ``shared_data`` fixture; the behaviour is also tested
on small files these tests write themselves (a clone of the vendor format, invented values)."""

import importlib.util
import json
from pathlib import Path

import pytest

from augdrake.cli.main import main as cli_main
from augdrake.errors import InputError
from augdrake.slocum import defaults as D
from augdrake.slocum.masterdata import read_masterdata
from augdrake.slocum.mission import load_mission, parse_mission

REPO = Path(__file__).resolve().parents[2]
R105 = Path("slocum") / "twr_r10.5"
CARD = R105 / "target-glider-electric-200"
STOCK = ["ab_init", "astock", "attcal", "bathtub", "breadcr", "clrabort", "freewig", "hold",
         "ice", "ini0", "ini_ice", "initial", "lastgasp", "loadsim", "nocop", "nofly",
         "pausehld", "recov", "sci_off", "sci_on", "setpitch", "status", "stock", "thrstock",
         "waterclr"]
LOADMISSION = {"ab_init", "clrabort", "ice", "ini_ice", "loadsim", "sci_off", "sci_on",
               "setpitch", "waterclr"}
# The only warnings left on the stock card, each with its reason. breadcr.mi (the under-ice
# breadcrumb mission) reads goto_l99.ma and yo99.ma, which the glider writes itself at the
# under-ice abort (masterdata 592-627); the card does not carry them, so the mission cannot fly
# until they exist - true of the card, said once per file.
EXPLAINED = {
    "breadcr": [("args_from_file", 90, "goto_l99.ma"), ("args_from_file", 98, "yo99.ma")],
}

# A clone of the vendor layout with invented values: C-comment wrapper lines, #define, END,
# a value glued to its units and a line with a second value (the two typos of release 10.5).
CLONE = """/*
# invented history line: Added b_arg: fake_arg(m) to yo
*/

#define MASTERDATA_SN    9999

/*
sensor: f_max_working_depth(m)   120.0  #! visible = True; min = 2.0; max = 1000.0
                                        # Clips the overdepth abort to this value
sensor: u_invented_setting(nodim)7   # glued to its units
sensor: sci_invented_channel(nodim)  0 0 # two values
sensor: x_internal(bool) 0.0 # true->in lab
behavior: yo
    b_arg: start_when(enum)      2       #! choices=start_when([0, 1, 2, 4])
    b_arg: d_target_depth(m)     33      #! min = 3.0; max = 1000.0
                                         # how deep
    b_arg: d_invented_arg(sec)   9
behavior: abend
    b_arg: overdepth(m)   10000.0
END
*/
"""


def card(tmp_path, mi: str, name="t.mi", mafiles=None) -> Path:
    (tmp_path / "missions").mkdir(parents=True, exist_ok=True)
    (tmp_path / "mafiles").mkdir(exist_ok=True)
    for n, text in (mafiles or {}).items():
        (tmp_path / "mafiles" / n).write_text(text)
    p = tmp_path / "missions" / name
    p.write_text(mi)
    return p


# --------------------------------------------------------------------------------------------
# the derived table


def test_shipped_table_is_what_the_generator_derives_from_the_vendor_file(shared_data):
    spec = importlib.util.spec_from_file_location("derive", REPO / "tools" /
                                                  "derive_r105_tables.py")
    derive = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(derive)
    text = derive.derive(shared_data / R105 / "masterdata")
    assert text == (REPO / "augdrake" / "slocum" / "data" / "twr-10.5.json").read_text()


def test_table_is_complete_for_release_10_5(shared_data):
    md = read_masterdata(shared_data / R105 / "masterdata")
    raw = (shared_data / R105 / "masterdata").read_text(encoding="latin-1").splitlines()
    # every definition line of the file (not the commented ones) is in the table
    n_sensor = sum(1 for ln in raw if ln.strip().startswith("sensor:"))
    n_barg = sum(1 for ln in raw if ln.strip().startswith("b_arg:"))
    n_beh = sum(1 for ln in raw if ln.strip().startswith("behavior:"))
    assert (n_sensor, n_barg, n_beh) == (2678, 375, 19)
    assert len(md.sensors) == 2678 and len(md.behaviors) == 19
    assert sum(len(a) for a in md.behaviors.values()) == 375
    assert md.serial == 3621
    # the vendor's two typos are read, and said
    assert md.sensors["c_svs603_num_fields_to_send"].default == 12
    assert md.sensors["sci_ocr507r_channel3"].default == 0
    assert [ln for ln, _ in md.problems] == [3749, 5275]
    table = D.load_table()
    for b, args in md.behaviors.items():
        for k, e in args.items():
            assert D.PROFILES["twr-10.5"].behaviors[b][k].firmware
            assert table["behaviors"][b]["args"][k]["line"] == e.line


@pytest.mark.parametrize("behavior, arg, default, unit", [
    ("surface", "force_iridium_use", None, None), ("surface", "min_time_between_gps_fixes",
                                                   None, None),
    ("abend", "vacuum_sample_time", 120.0, "sec"),
    ("abend", "remaining_charge_sample_time", 60.0, "sec"),
    ("yo", "d_max_thermal_charge_time", None, None), ("compass_cal", "num_samples", None, None),
    ("drift_at_depth", "start_dist_from_target", None, None),
    ("drift_at_depth", "bpump_db_frac_dz", None, None),
    ("drift_at_depth", "wait_for_pitch", None, None), ("drift_at_depth", "battpos_db", None,
                                                       None),
    ("sensors_in", "c_logger_on", -1.0, "sec"), ("sensors_in", "c_dvl_on", -1.0, "sec"),
])
def test_arguments_issue_21_found_missing_are_there(behavior, arg, default, unit):
    a = D.BEHAVIORS[behavior][arg]
    assert a.firmware and a.line is not None and a.unit
    if default is not None:
        assert (a.default, a.unit) == (default, unit)


def test_overlay_defaults_agree_with_masterdata():
    """Every b_arg default is the masterdata one; a setting (u_/f_) differs only where the
    spec says so (defaults._KEEP_SENSOR, each with its section)."""
    table = D.load_table()
    for b, blk in table["behaviors"].items():
        for k, e in blk["args"].items():
            assert D.BEHAVIORS[b][k].default == e["default"], (b, k)
    differ = {k for k, e in table["sensors"].items()
              if k.startswith(("u_", "f_")) and D.SENSORS[k].default != e["default"]}
    assert differ == set(D._KEEP_SENSOR)
    # the overlay's codes and ranges survive, and a few R10.5 values that were wrong before
    assert D.BEHAVIORS["surface"]["keystroke_wait_time"].hi == 900
    assert D.BEHAVIORS["abend"]["reqd_free_heap"].default == 50000
    assert D.BEHAVIORS["prepare_to_dive"]["max_thermal_charge_time"].default == 120
    assert D.BEHAVIORS["climb_to"]["speed_min"].default == 100
    assert D.BEHAVIORS["dive_to"]["use_pitch"].default == 1          # spec 8.1, internal
    assert not D.BEHAVIORS["goto_list"]["utm_zd"].firmware           # augdrake extension


# --------------------------------------------------------------------------------------------
# the masterdata reader and --masterdata


def test_reader_on_a_clone_of_the_vendor_format(tmp_path):
    p = tmp_path / "masterdata"
    p.write_text(CLONE.replace("\n", "\r\n"))
    md = read_masterdata(p)
    assert md.serial == 9999
    assert set(md.sensors) == {"f_max_working_depth", "u_invented_setting",
                               "sci_invented_channel", "x_internal"}
    assert md.sensors["u_invented_setting"].default == 7
    assert md.sensors["f_max_working_depth"].doc == "Clips the overdepth abort to this value"
    yo = md.behaviors["yo"]
    assert yo["start_when"].choices == (0, 1, 2, 4)
    assert (yo["d_target_depth"].default, yo["d_target_depth"].unit) == (33, "m")
    assert [ln for ln, _ in md.problems] == [10, 11]


def test_masterdata_option_reads_the_file_as_shipped(tmp_path, capsys):
    md = tmp_path / "masterdata"
    md.write_text(CLONE)
    mi = card(tmp_path, "sensor: u_invented_setting(nodim) 3\n"
                        "sensor: sci_invented_channel(nodim) 1\n"
                        "behavior: abend\nbehavior: yo\n    b_arg: d_invented_arg(sec) 4\n")
    m = parse_mission(mi, masterdata=md, strict=True)
    assert not m.errors and not m.warnings, m.diagnostics
    yo = m.behaviors[1].args
    assert yo["d_target_depth"].value == 33 and yo["d_target_depth"].where() == "masterdata:15"
    assert yo["d_invented_arg"].value == 4
    assert m.sensor("f_max_working_depth") == 120
    # the clone's table lists fewer codes: start_when 0 is allowed, 7 is not
    assert m.profile.behaviors["yo"]["start_when"].choices == (0, 1, 2, 4)
    # without the file the same names are not in the shipped table: warnings naming it
    w = parse_mission(mi).warnings
    assert sorted(d.field for d in w) == ["d_invented_arg", "sci_invented_channel",
                                          "u_invented_setting"]
    assert all("not in the twr-10.5 masterdata table" in d.message for d in w)
    assert cli_main(["mission", "check", str(mi), "--masterdata", str(md), "--quiet"]) == 0
    assert "0 error(s), 0 warning(s)" in capsys.readouterr().out
    assert cli_main(["mission", "check", str(mi), "--strict", "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "t.mi:1: error: u_invented_setting: sensor is not in the twr-10.5 masterdata" in err


def test_vendor_masterdata_every_sensor_known(shared_data, tmp_path):
    md = shared_data / R105 / "masterdata"
    names = list(read_masterdata(md).sensors)[::97]
    mi = card(tmp_path, "".join(f"sensor: {n}(x) 0\n" for n in names) + "behavior: abend\n")
    for kw in ({}, {"masterdata": md}):
        m = parse_mission(mi, strict=True, **kw)
        assert not m.errors and not m.warnings, m.diagnostics


def test_unreadable_masterdata_is_one_error(tmp_path):
    mi = card(tmp_path, "behavior: abend\n")
    m = parse_mission(mi, masterdata=tmp_path / "nope")
    assert [d.message.split(" (")[0] for d in m.errors] == ["masterdata file cannot be read"]
    (tmp_path / "empty").write_text("/*\n# nothing\n*/\n")
    m = parse_mission(mi, masterdata=tmp_path / "empty")
    assert "not a masterdata file" in m.errors[0].message


# --------------------------------------------------------------------------------------------
# profiles


BSD_EXAMPLE = """behavior: abend
behavior: surface                      # BSD asks for a surfacing: mode bit 0
    b_arg: start_when(enum)    15
    b_arg: when_secs(sec)       1      # mask
    b_arg: end_action(enum)     2
behavior: set_heading                  # BSD heading while mode bit 1 is set
    b_arg: use_heading(enum)    1
    b_arg: heading_value(X) 1000000    # u_mission_param_a
    b_arg: start_when(enum)    15
    b_arg: stop_when(enum)     15
    b_arg: when_secs(sec)       2      # mask
    b_arg: end_action(enum)     2
behavior: set_heading                  # fallback so heading is never idle
    b_arg: use_heading(enum)    1
    b_arg: heading_value(X)  3.1416    # south (magnetic)
    b_arg: start_when(enum)     0
behavior: yo
    b_arg: d_target_depth(m) 1000001   # u_mission_param_b
    b_arg: start_when(enum)     2
    b_arg: end_action(enum)     2
behavior: goto_wpt
    b_arg: start_when(enum)    15
    b_arg: stop_when(enum)      5
    b_arg: when_secs(sec)       4
"""


def test_spec_backseat_example_is_accepted_under_bsd(tmp_path):
    """Spec 18's invented fragment (plus a mode-bit goto_wpt): valid under bsd, where code
    15 is the mission-mode test and 1000000+k refer to u_mission_param_*."""
    p = card(tmp_path, BSD_EXAMPLE)
    m = parse_mission(p, profile="bsd", strict=True)
    assert not m.errors and not m.warnings, m.diagnostics
    assert m.behaviors[2].args["heading_value"].ref == "u_mission_param_a"
    assert m.behaviors[4].args["d_target_depth"].ref == "u_mission_param_b"
    # release 10.5: 15 is not a surface or goto_wpt start code, and 1e6 is a plain number
    m = parse_mission(p)
    assert [(d.line, d.field) for d in m.errors] == [(3, "start_when"), (22, "start_when")]
    assert "profile twr-10.5" in m.errors[0].message
    assert m.behaviors[2].args["heading_value"].ref is None
    with pytest.raises(InputError, match="profile"):
        parse_mission(p, profile="twr-9")


def test_shipped_backseat_example_is_clean_under_bsd():
    m = parse_mission(REPO / "examples" / "bsd_card" / "missions" / "bsd_yo.mi", profile="bsd",
                      strict=True)
    assert not m.errors and not m.warnings, m.diagnostics
    # c_extctl_on (sensors_in) is newer firmware's: named in a warning under twr-10.5
    m = parse_mission(REPO / "examples" / "bsd_card" / "missions" / "bsd_yo.mi")
    assert "c_extctl_on" in {d.field for d in m.warnings}


def test_large_values_are_numbers_in_10_5(tmp_path):
    p = card(tmp_path, """behavior: abend
    b_arg: max_wpt_distance(m)  5e9
behavior: surface
    b_arg: start_when(enum)  9
    b_arg: when_secs(sec)  8640000
""")
    m = parse_mission(p)
    assert not m.errors and not m.warnings
    ab, sf = m.behaviors[0].args, m.behaviors[1].args
    assert (ab["max_wpt_distance"].value, ab["max_wpt_distance"].ref) == (5e9, None)
    assert (sf["when_secs"].value, sf["when_secs"].ref) == (8640000, None)
    # under bsd both are beyond u_mission_param_x: errors
    assert {d.field for d in parse_mission(p, profile="bsd").errors} == {"max_wpt_distance",
                                                                         "when_secs"}


def test_scenario_profile_reaches_the_parser(tmp_path):
    from augdrake.scenario import load_scenario
    p = card(tmp_path, BSD_EXAMPLE + "behavior: sensors_in\n")
    for n in ("yo10.ma",):
        (tmp_path / "mafiles" / n).write_text((REPO / "missions" / "woods_hole" / "mafiles" /
                                               n).read_text())
    scn = tmp_path / "s.yaml"
    text = ("name: s\norigin: {lat_deg: 41.52, lon_deg: -70.68}\nduration_s: 60\n"
            "start_utc: '2021-04-10T14:52:00Z'\nvehicles:\n"
            "  - name: g\n    vehicle: field\n    mission:\n      slocum:\n"
            f"        file: {p}\n        profile: PROFILE\n")
    scn.write_text(text.replace("PROFILE", "bsd"))
    s = load_scenario(scn)
    assert s.vehicles[0].mission.slocum.profile == "bsd"
    scn.write_text(text.replace("PROFILE", "twr-10.5"))
    with pytest.raises(InputError, match="not an allowed code for surface in profile twr"):
        load_scenario(scn)
    # masterdata: relative to the scenario, read as shipped, passed to the parser
    (tmp_path / "md").write_text(CLONE)
    scn.write_text(text.replace("PROFILE", "bsd") + "        masterdata: md\n")
    from augdrake.scenario import load_slocum_mission
    m = load_slocum_mission(load_scenario(scn).vehicles[0].mission.slocum)
    assert m.masterdata == str(tmp_path / "md") and m.profile.name == "bsd"
    assert m.behaviors[4].args["d_target_depth"].ref == "u_mission_param_b"
    assert m.profile.behaviors["yo"]["d_invented_arg"].firmware
    scn.write_text(text.replace("PROFILE", "bsdx"))
    with pytest.raises(InputError, match="unknown firmware profile") as e:
        load_scenario(scn)
    assert e.value.field.endswith("slocum.profile")


# --------------------------------------------------------------------------------------------
# loadmission files and the check's output


def test_loadmission_file_is_valid_and_says_what_it_sets(tmp_path, capsys):
    p = card(tmp_path, "# setpitch-like\nsensor: c_pitch(rad) -0.2\nsensor: c_battpos(in) 0.3\n",
             name="setp.mi")
    m = parse_mission(p, strict=True)
    assert m.is_loadmission and not m.errors and not m.warnings
    assert {k: v.value for k, v in m.sensors.items()} == {"c_pitch": -0.2, "c_battpos": 0.3}
    with pytest.raises(InputError, match="loadmission file"):
        load_mission(p).require_behaviors()
    assert cli_main(["mission", "check", str(p)]) == 0
    out = capsys.readouterr().out
    assert "sensors set:" in out and "c_battpos" in out and "setp.mi:3" in out
    assert "0 error(s), 0 warning(s) (loadmission file: sensor lines only)" in out


def test_check_prints_problems_first_in_line_order(tmp_path, capsys):
    p = card(tmp_path, """behavior: abend
    b_arg: overtyme(s) 10
behavior: yo
    b_arg: args_from_file(enum) 3
    b_arg: start_when(enum) 3
sensor: m_invented(nodim) 1
""", mafiles={"yo03.ma": "behavior_name=yo\n<start:b_arg>\n b_arg: d_nonsense(m) 4\n"
                         "<end:b_arg>\n"})
    assert cli_main(["mission", "check", str(p)]) == 2
    cap = capsys.readouterr()
    lines = cap.out.splitlines()
    first = lines.index(next(ln for ln in lines if ln.startswith("mission ")))
    problems = [ln.split(": ")[0].rsplit("/", 1)[1] + " " + ln.split(": ")[1]
                for ln in lines[:first]]
    # (t.mi:3 is the note on yo's default altitude target; the t.mi:5 error is on stderr)
    assert problems == ["t.mi:2 warning", "t.mi:6 warning", "yo03.ma:3 warning"]
    assert "t.mi:5: error: start_when" in cap.err
    assert lines[-1] == "1 error(s), 3 warning(s)"


# --------------------------------------------------------------------------------------------
# the stock release-10.5 missions


@pytest.mark.parametrize("name", STOCK)
def test_stock_mission_passes_check(shared_data, name):
    mi = shared_data / CARD / "missions" / f"{name}.mi"
    m = parse_mission(mi, shared_data / CARD / "mafiles")
    assert not m.errors, [d.one_line() for d in m.errors]
    got = [(d.field, d.line, Path(d.file).name) for d in m.warnings]
    want = EXPLAINED.get(name, [])
    assert [(f, ln) for f, ln, _ in got] == [(f, ln) for f, ln, _ in want]
    for (_, _, _), (_, _, ma), d in zip(got, want, m.warnings):
        assert ma in d.message and "writes it" in d.message
    assert m.is_loadmission == (name in LOADMISSION)
    # every name they use is in the table: strict, and with the vendor's own file, too
    m = parse_mission(mi, shared_data / CARD / "mafiles", strict=True,
                      masterdata=shared_data / R105 / "masterdata")
    assert not m.errors and len(m.warnings) == len(want)


def test_stock_flying_missions_load_for_flight(shared_data):
    flying = [n for n in STOCK if n not in LOADMISSION and n != "breadcr"]
    for n in flying:
        m = load_mission(shared_data / CARD / "missions" / f"{n}.mi",
                         shared_data / CARD / "mafiles")
        m.require_behaviors()
        assert m.behaviors[0].name == "abend"
    with pytest.raises(InputError, match="goto_l99.ma, which the glider writes itself"):
        load_mission(shared_data / CARD / "missions" / "breadcr.mi",
                     shared_data / CARD / "mafiles").require_behaviors()


def test_table_file_is_json_with_sorted_entries():
    d = json.loads((REPO / "augdrake" / "slocum" / "data" / "twr-10.5.json").read_text())
    assert d["masterdata_sn"] == 3621 and len(d["sensors"]) == 2678


def test_reread_keeps_the_profile(tmp_path):
    """^F re-reads the mission under the profile it was loaded with: references stay
    references in bsd."""
    from augdrake.slocum.engine import SlocumEngine
    p = card(tmp_path, BSD_EXAMPLE + "behavior: sensors_in\n")
    eng = SlocumEngine(load_mission(p, profile="bsd"))
    assert eng.profile == "bsd" and eng.behaviors[2].k.refs == {
        "heading_value": "u_mission_param_a"}
    assert eng.reread()
    assert eng.mission.profile.name == "bsd"
    assert eng.behaviors[2].k.refs == {"heading_value": "u_mission_param_a"}


def test_simulated_list_is_the_engines():
    from augdrake.slocum.engine import BEHAVIOR_CLASSES
    assert set(D.SIMULATED) == set(BEHAVIOR_CLASSES)
    assert not set(D.NOT_SIMULATED) & set(D.SIMULATED)
