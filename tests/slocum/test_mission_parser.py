"""Parser / linter for .mi and .ma files (spec sections 3-7, checklist 19)."""

from pathlib import Path

import pytest

from augdrake.cli.main import main as cli_main
from augdrake.errors import InputError
from augdrake.slocum import defaults as D
from augdrake.slocum.mission import (ddmm_to_deg, deg_to_ddmm, load_mission, parse_mission)

REPO = Path(__file__).resolve().parents[2]
MISSIONS = REPO / "missions"


def card(tmp_path, mi: str, mafiles: dict[str, str] | None = None, crlf=False):
    (tmp_path / "missions").mkdir()
    (tmp_path / "mafiles").mkdir()
    nl = "\r\n" if crlf else "\n"
    p = tmp_path / "missions" / "t.mi"
    p.write_bytes(mi.replace("\n", nl).encode())
    for name, text in (mafiles or {}).items():
        (tmp_path / "mafiles" / name).write_bytes(text.replace("\n", nl).encode())
    return p


def msgs(m, level=None):
    return [d for d in m.diagnostics if level is None or d.level == level]


BASE = """behavior: abend
    b_arg: overdepth(m) 30
"""


def test_ddmm_conversion_round_trip():
    assert ddmm_to_deg(-1027.5) == pytest.approx(-10.458333333, abs=1e-9)
    assert ddmm_to_deg(3812.25) == pytest.approx(38.204166667, abs=1e-9)
    assert ddmm_to_deg(512.5) == pytest.approx(5.208333333, abs=1e-9)   # 00512.50 east
    for d in (-70.68, 41.52, 0.5, -0.01, 179.99):
        assert ddmm_to_deg(deg_to_ddmm(d)) == pytest.approx(d, abs=1e-12)


def test_lexical_rules_crlf_bom_tabs_comments_units(tmp_path):
    mi = ("\ufeff# header comment\n"
          "sensor: u_use_current_correction(nodim) 0   # trailing comment\n"
          "behavior:\tabend\n"
          "\tb_arg: overdepth(m)\t\t+30.\n"
          "  b_arg:overtime(sec) 1e3\n"                  # glued keyword: warning
          "    b_arg: samedepth_for (sec) .050\n"        # space before units: warning
          "behavior: prepare_to_dive\n"
          "    b_arg: wait_time(s) 0600\n"
          "behavior: prepare_to_dive\n"
          "    b_arg: wait_time(sec) 10\n"
          "    b_arg: wait_time(sec) 20\n")              # duplicate: last wins, warning
    p = card(tmp_path, mi, crlf=True)
    p.write_bytes(b"\xef\xbb\xbf" + p.read_bytes().replace("\ufeff".encode(), b""))
    m = parse_mission(p)
    assert not m.errors, [d.one_line() for d in m.errors]
    ab = m.behaviors[0].args
    assert ab["overdepth"].value == 30.0 and ab["overdepth"].line == 4
    assert ab["overtime"].value == 1000.0
    assert ab["samedepth_for"].value == 0.05
    assert m.behaviors[1].value("wait_time") == 600.0
    assert m.behaviors[2].value("wait_time") == 20.0
    assert m.behaviors[2].args["wait_time"].line == 11
    assert m.sensors["u_use_current_correction"].value == 0.0
    warn = " ".join(d.message for d in m.warnings)
    assert "followed by a space" in warn and "space between" in warn and "twice" in warn
    assert [b.instance for b in m.behaviors] == ["abend_1", "prepare_to_dive_2",
                                                 "prepare_to_dive_3"]


def test_args_from_file_naming_precedence_and_case(tmp_path):
    mi = BASE + """behavior: yo
    b_arg: args_from_file(enum) 01
    b_arg: d_target_depth(m) 30        # overridden by the .ma
    b_arg: c_target_depth(m) 4         # only in the .mi
behavior: surface
    b_arg: args_from_file(enum) 7
"""
    yo = """# leading comment
Behavior_Name = Yo
<START:b_arg>
    b_arg: d_target_depth(m) 40
    sensor: u_reqd_depth_at_surface(m) 3
<end:b_arg>
long prose after the end tag is ignored with a warning
"""
    surf = "behavior_name=surface\n<start:b_arg>\nb_arg: end_action(enum) 0\n<end:b_arg>\n"
    p = card(tmp_path, mi, {"YO01.MA": yo, "surfac07.ma": surf})
    m = parse_mission(p)
    assert not m.errors, [d.one_line() for d in m.errors]
    y = m.behaviors[1]
    assert Path(y.ma_file).name == "YO01.MA"
    assert y.args["d_target_depth"].value == 40 and y.args["d_target_depth"].origin == "ma"
    assert y.args["c_target_depth"].value == 4 and y.args["c_target_depth"].origin == "mi"
    assert y.args["d_pitch_value"].origin == "default"
    assert y.args["d_pitch_value"].value == D.BEHAVIORS["yo"]["d_pitch_value"].default
    assert m.sensors["u_reqd_depth_at_surface"].value == 3
    assert m.behaviors[2].value("end_action") == 0
    infos = [d for d in m.diagnostics if d.level == "info" and d.field == "d_target_depth"]
    assert infos and "30" in infos[0].message and "40" in infos[0].message
    assert any("ignored" in d.message for d in m.warnings)
    assert D.ma_filename("goto_list", 7) == "goto_l07.ma"
    assert D.ma_filename("drift_at_depth", 7) == "drift_07.ma"
    assert D.ma_filename("yo", 7) == "yo07.ma"


def test_goto_list_waypoints_file_and_num_waypoints_mismatch(tmp_path):
    mi = BASE + "behavior: goto_list\n    b_arg: args_from_file(enum) 21\n"
    ma = """behavior_name=goto_list
<start:b_arg>
    b_arg: num_waypoints(nodim) 4
<end:b_arg>
<start:waypoints>
-1027.5000  3812.2500    # A
# -1025.0000  3813.7500    commented out
-1022.5000  3812.0000 | B note
00512.50    -0512.5
<end:waypoints>
"""
    m = parse_mission(card(tmp_path, mi, {"goto_l21.ma": ma}))
    assert not m.errors
    wp = m.behaviors[1].waypoints
    assert len(wp) == 3
    assert wp[0].lon_deg == pytest.approx(-10.458333, abs=1e-6)
    assert wp[0].lat_deg == pytest.approx(38.204167, abs=1e-6)
    assert wp[2].lon_deg == pytest.approx(5.208333, abs=1e-6)
    assert wp[2].lat_deg == pytest.approx(-5.208333, abs=1e-6)
    w = [d for d in m.warnings if d.field == "num_waypoints"]
    assert w and w[0].line == 3 and "3 listed" in w[0].message


@pytest.mark.parametrize("line, needle", [
    ("-1075.0000  3812.2500", "minutes 75"),
    ("-1027.5000  9112.0000", "beyond +-90"),
    ("69696969  3812.0", "sentinel"),
    ("-1027.5000", "needs longitude and latitude"),
    ("abc  3812.0", "not two numbers"),
])
def test_bad_waypoint_lines_are_errors_with_line(tmp_path, line, needle):
    ma = f"behavior_name=goto_list\n<start:waypoints>\n{line}\n<end:waypoints>\n"
    m = parse_mission(card(tmp_path, BASE + "behavior: goto_list\nb_arg: args_from_file(enum) 2\n",
                           {"goto_l02.ma": ma}))
    errs = [d for d in m.errors if d.file.endswith("goto_l02.ma")]
    assert errs and errs[0].line == 3 and needle in errs[0].message, m.diagnostics
    with pytest.raises(InputError) as e:
        load_mission(m.path)
    assert "goto_l02.ma:3" in str(e.value)


def test_inline_waypoints_and_ddmm_lookalike_warning(tmp_path):
    mi = BASE + """behavior: goto_list
    b_arg: num_waypoints(nodim) 2
    b_arg: wpt_units_0(enum) 2
    b_arg: wpt_x_0(lon) -7040.5
    b_arg: wpt_y_0(lat) 4130.6
    b_arg: wpt_x_1(m) -7041.0
    b_arg: wpt_y_1(m) 4131.6
"""
    m = parse_mission(card(tmp_path, mi))
    assert not m.errors
    wp = m.behaviors[1].waypoints
    assert [w.units for w in wp] == [2, 0]
    assert wp[0].lat_deg == pytest.approx(41.51)
    w = [d for d in m.warnings if d.field == "wpt_units_1"]
    assert w and "look like DDMM" in w[0].message


def test_missing_ma_error_vs_sample_warning(tmp_path):
    mi = BASE + ("behavior: yo\n b_arg: args_from_file(enum) 3\n"
                 "behavior: sample\n b_arg: args_from_file(enum) 3\n")
    m = parse_mission(card(tmp_path, mi))
    assert [d.field for d in m.errors] == ["args_from_file"]
    assert "yo03.ma" in m.errors[0].message and m.errors[0].line == 4
    assert any("sample03.ma" in d.message for d in m.warnings)


def test_deref_threshold(tmp_path):
    mi = BASE + """behavior: set_heading
    b_arg: use_heading(enum) 1
    b_arg: heading_value(X) 1000000
behavior: yo
    b_arg: d_target_depth(m) 1000023
    b_arg: c_target_depth(m) 1000.0
behavior: dive_to
    b_arg: target_depth(m) 1000024
"""
    p = card(tmp_path, mi)
    m = parse_mission(p, profile="bsd")
    sh, yo = m.behaviors[1], m.behaviors[2]
    assert sh.args["heading_value"].ref == "u_mission_param_a"
    assert yo.args["d_target_depth"].ref == "u_mission_param_x"
    assert yo.args["c_target_depth"].ref is None
    assert [(d.field, d.line) for d in m.errors] == [("target_depth", 10)]
    assert "u_mission_param_a.._x" in m.errors[0].message
    # release 10.5 has no u_mission_param sensors: the same values are plain numbers
    m = parse_mission(p)
    assert not m.errors
    sh, yo, dt = m.behaviors[1], m.behaviors[2], m.behaviors[3]
    assert sh.args["heading_value"].ref is None and sh.args["heading_value"].value == 1e6
    assert dt.args["target_depth"].ref is None and dt.args["target_depth"].value == 1000024
    assert [d.field for d in m.diagnostics if "would refer to" in d.message] == [
        "heading_value", "d_target_depth"]


def test_deref_in_twr_when_the_mission_sets_the_parameter(tmp_path):
    """Spec 8.2: in twr-10.5 the dereference still works for a parameter the user defines."""
    mi = "sensor: u_mission_param_c(X) 25\n" + BASE + \
        "behavior: yo\n    b_arg: d_target_depth(m) 1000002\n    b_arg: c_target_depth(m) 1000003\n"
    m = parse_mission(card(tmp_path, mi))
    yo = m.behaviors[1].args
    assert yo["d_target_depth"].ref == "u_mission_param_c" and yo["c_target_depth"].ref is None
    # the sensor itself is not a 10.5 one: said so, by the table's name
    assert [d.message for d in m.warnings if d.field == "u_mission_param_c"] == [
        "sensor is not in the twr-10.5 masterdata table (augdrake models it)"]
    (tmp_path / "b").mkdir()
    assert not [d for d in parse_mission(card(tmp_path / "b", mi), profile="bsd").warnings
                if d.field == "u_mission_param_c"]


def test_strict_vs_lenient(tmp_path):
    mi = BASE + "behavior: yo\n    b_arg: d_targt_depth(m) 30 extra\n"
    p = card(tmp_path, mi)
    # an argument the table lacks is a warning naming the table; stray text stays an error
    m = parse_mission(p)
    assert [(d.level, d.field) for d in m.diagnostics if d.line == 4] == [
        ("error", "d_targt_depth"), ("warning", "d_targt_depth")]
    assert "not in the twr-10.5 masterdata table" in m.warnings[0].message
    assert len(parse_mission(p, strict=True).errors) == 2
    lenient = parse_mission(p, lenient=True)
    assert not lenient.errors and len(lenient.warnings) >= 2


def test_structural_errors(tmp_path):
    mi = "b_arg: overdepth(m) 30\nbehavior: abend\nfly: fast\nsensor: m_whatever 3\n"
    m = parse_mission(card(tmp_path, mi))
    assert [(d.line, d.level) for d in m.errors] == [(1, "error"), (3, "error")]
    assert "before any behavior" in m.errors[0].message
    assert any(d.field == "m_whatever" for d in m.warnings)


def test_no_abend_and_heading_sentinel(tmp_path):
    m = parse_mission(card(tmp_path, "behavior: set_heading\n b_arg: use_heading(enum) 1\n"))
    assert any("MS_ABORT_NO_ABEND_BEHAVIOR (31)" in d.message for d in m.warnings)
    assert [d.field for d in m.errors] == ["heading_value"]


def test_shipped_missions_are_clean():
    for mi in sorted(MISSIONS.glob("*/missions/*.mi")):
        if mi.parent.parent.name == "broken":
            continue
        m = parse_mission(mi)
        assert not m.errors and not m.warnings, (mi, [d.one_line() for d in m.diagnostics])
    m = load_mission(MISSIONS / "woods_hole/missions/wh_yo.mi")
    assert [b.name for b in m.behaviors][:2] == ["abend", "surface"]
    assert m.sensor("f_max_working_depth") == 100          # from autoexec.mi
    assert not m.deep_pump
    assert load_mission(MISSIONS / "deep_1000/missions/deep.mi").deep_pump


def test_broken_mission_reports_every_bad_line():
    m = parse_mission(MISSIONS / "broken/missions/broken.mi")
    got = [(Path(d.file).name, d.line) for d in m.errors]      # in line order
    assert got == [("broken.mi", 6), ("broken.mi", 10), ("broken.mi", 11), ("broken.mi", 12),
                   ("broken.mi", 14), ("goto_l31.ma", 8)]
    # the misspelt argument is not in the firmware's table: a warning (an error with strict)
    assert [(Path(d.file).name, d.line) for d in m.warnings] == [("broken.mi", 4),
                                                                  ("goto_l31.ma", 3)]
    assert m.warnings[0].message == ("abend argument is not in the twr-10.5 masterdata table: "
                                     "ignored (did you mean overtime?)")
    assert [d.line for d in parse_mission(MISSIONS / "broken/missions/broken.mi",
                                          strict=True).errors][0] == 4


def test_cli_check(capsys):
    rc = cli_main(["mission", "check", str(MISSIONS / "woods_hole/missions/wh_yo.mi")])
    out = capsys.readouterr().out
    assert rc == 0
    assert "surface_2  [wh_yo.mi:18]  args from surfac12.ma" in out
    assert "start_when" in out and "surfac12.ma:4" in out
    assert "waypoint 1: lat 41.525000 lon -70.663333" in out
    assert "0 error(s), 0 warning(s)" in out
    rc = cli_main(["mission", "check", str(MISSIONS / "broken/missions/broken.mi"), "--quiet"])
    cap = capsys.readouterr()
    assert rc == 2 and "broken.mi:12: error: hover_forever: unknown behavior" in cap.err
    assert "6 error(s), 2 warning(s)" in cap.out


def test_cli_mission_run_writes_logs(tmp_path, capsys):
    rc = cli_main(["mission", "run", str(MISSIONS / "woods_hole/missions/wh_box.mi"),
                   "--start", "41.52,-70.68", "--duration", "360", "--model", "kinematic",
                   "--out", str(tmp_path)])
    cap = capsys.readouterr()
    out = cap.out
    assert rc == 0 and "0.10 h simulated" in out and "x_mission_status in progress" in out
    assert "set-up" in out and "simulation loop" in out
    assert "\r" not in cap.err           # not a terminal: no progress line
    from augdrake.io.dba import read_dba
    tags, names, units, data = read_dba(tmp_path / "wh_box.dba")
    assert tags["mission_name"] == "WH_BOX.MI" and data.shape[0] == 90   # t = 0..356 s
    assert data[:, names.index("m_depth")].max() > 3.0
    assert "behavior yo_4: STATE Waiting for Activation -> Active" in \
        (tmp_path / "wh_box.log").read_text()
    assert cli_main(["mission", "run", str(MISSIONS / "woods_hole/missions/wh_box.mi"),
                     "--start", "north"]) == 2
    # the old --hours: the same run, with a warning naming its replacement
    dba = (tmp_path / "wh_box.dba").read_bytes()
    rc = cli_main(["mission", "run", str(MISSIONS / "woods_hole/missions/wh_box.mi"),
                   "--start", "41.52,-70.68", "--hours", "0.1", "--model", "kinematic",
                   "--out", str(tmp_path / "h")])
    cap = capsys.readouterr()
    assert rc == 0 and "--hours is deprecated, use --duration 360" in cap.err
    assert (tmp_path / "h" / "wh_box.dba").read_bytes() == dba
    assert cli_main(["mission", "run", str(MISSIONS / "woods_hole/missions/wh_box.mi"),
                     "--start", "41.52,-70.68", "--hours", "1", "--duration", "60"]) == 2
    assert "give --duration S (seconds) only" in capsys.readouterr().err


def test_user_masterdata_is_the_lowest_layer(tmp_path, capsys):
    md = tmp_path / "masterdata.mi"
    md.write_text("# firmware 10.x defaults (invented)\n"
                  "sensor: f_max_working_depth(m) 200\n"
                  "sensor: u_reqd_depth_at_surface(m) 3\n"
                  "behavior: yo\n"
                  "    b_arg: d_target_depth(m) 20\n"
                  "    b_arg: d_new_firmware_arg(nodim) 7\n"
                  "behavior: thermal_engine_thing\n")
    mi = BASE + ("behavior: yo\n    b_arg: c_target_depth(m) 4\n"
                 "    b_arg: d_new_firmware_arg(nodim) 8\n")
    p = card(tmp_path, mi)
    m = parse_mission(p, masterdata=md)
    assert not m.errors, m.diagnostics
    yo = m.behaviors[1].args
    assert yo["d_target_depth"].value == 20 and yo["d_target_depth"].origin == "masterdata"
    assert yo["d_target_depth"].where() == "masterdata.mi:5"
    assert yo["c_target_depth"].origin == "mi"
    assert yo["d_new_firmware_arg"].value == 8 and yo["d_new_firmware_arg"].origin == "mi"
    assert yo["c_target_depth"].value == 4
    assert m.sensor("f_max_working_depth") == 200
    assert any("thermal_engine_thing" in d.message for d in m.diagnostics)
    # without it, the unknown firmware argument is a warning, an error in strict mode
    assert [d.field for d in parse_mission(p).warnings] == ["d_new_firmware_arg"]
    assert [d.field for d in parse_mission(p, strict=True).errors] == ["d_new_firmware_arg"]
    rc = cli_main(["mission", "check", str(p), "--masterdata", str(md), "--changed"])
    out = capsys.readouterr().out
    assert rc == 0 and "masterdata.mi:5" in out and f"masterdata {md}" in out


@pytest.mark.parametrize("yo_args, sensors, warned", [
    # the firmware pings on its own (x_alt_time): c_alt_time -1 is no reason to warn
    ("    b_arg: d_target_altitude(m) 4\n", "    b_arg: c_alt_time(sec) -1\n", None),
    ("    b_arg: d_target_altitude(m) 4\n", "", None),
    # readings closer than u_min_altimeter (2 m) are rejected as short
    ("    b_arg: d_target_altitude(m) 1.5\n", "", "u_min_altimeter (2 m)"),
    ("    b_arg: d_target_altitude(m) 4\n", "sensor: u_min_altimeter(m) 5\n", "u_min_altimeter (5 m)"),
    ("    b_arg: d_target_altitude(m) 120\n", "", "u_max_altimeter (100 m)"),
    # a dive that never goes below u_alt_min_depth never uses the altimeter
    ("    b_arg: d_target_altitude(m) 4\n", "sensor: u_alt_min_depth(m) 25\n",
     "u_alt_min_depth (25 m)")])
def test_altitude_target_the_firmware_cannot_act_on_is_warned(tmp_path, yo_args, sensors,
                                                             warned):
    sensor_lines = sensors if sensors.startswith("sensor:") else ""
    sensors_in = "" if sensor_lines else sensors
    mi = (sensor_lines + BASE + "behavior: yo\n    b_arg: d_target_depth(m) 20\n" + yo_args
          + "behavior: sensors_in\n" + sensors_in)
    m = parse_mission(card(tmp_path, mi))
    w = [d for d in m.warnings if d.field == "d_target_altitude"]
    assert [warned in d.message for d in w] == ([True] if warned else [])
    if warned:
        assert w[0].line == 5 + (1 if sensor_lines else 0)
    # the same altitude target off: nothing to warn about
    (tmp_path / "off").mkdir()
    m = parse_mission(card(tmp_path / "off", mi.replace(yo_args,
                                                        "    b_arg: d_target_altitude(m) -1\n")))
    assert not [d for d in m.warnings if d.field == "d_target_altitude"]
