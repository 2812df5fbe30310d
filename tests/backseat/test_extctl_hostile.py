"""Issue 23, "one valid backseat sentence kills the mission": every sentence the glider accepts,
with hostile fields (overlong names, paths out of the card, huge/inf/nan numbers, indices out of
range, values no glider quantity has), is answered $ER and logged; a value the mission cannot fly
is refused, not applied, and the engine flies on."""

import base64
import math
import os
import shutil
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).parent))
sys.path.insert(0, str(Path(__file__).parents[1] / "slocum"))
from bsd_sim import EXAMPLES, INI  # noqa: E402
from glider_plant import CrudePlant  # noqa: E402

from augdrake.backseat import apply_pending  # noqa: E402
from augdrake.slocum import extctl  # noqa: E402
from augdrake.slocum.engine import SlocumEngine  # noqa: E402
from augdrake.slocum.extctl import ExtctlSession, frame, load_extctl_ini  # noqa: E402
from augdrake.slocum.mission import load_mission  # noqa: E402
from augdrake.slocum.sane import check_value, check_write  # noqa: E402

MISSION = EXAMPLES / "bsd_card" / "missions" / "bsd_yo.mi"
ORIGIN = (41.545, -70.69)


class Glider:
    """The bsd_yo mission's engine behind a real extctl session, on a crude plant: what the
    backseat endpoint does each cycle, without a transport."""

    def __init__(self, tmp_path, card=EXAMPLES / "bsd_card"):
        self.mission = load_mission(MISSION, profile="bsd")
        self.eng = SlocumEngine(self.mission, origin_latlon=ORIGIN)
        self.log = []
        self.s = ExtctlSession(load_extctl_ini(INI), card_root=card,
                               write_root=tmp_path / "science",
                               on_log=lambda level, text: self.log.append((level, text)),
                               check=lambda n, v: check_write(self.eng.mission, n, v,
                                                              self.eng.s))
        self.plant = CrudePlant(*ORIGIN)
        self.t = 0.0
        self.eng.step(self.t, self.plant.sensors())

    def send(self, *bodies) -> list[str]:
        """Sentences in, the glider's replies (bodies) out, then one control cycle."""
        for b in bodies:
            self.s.feed(frame(b) if isinstance(b, str) else b)
        out = [ln.split("*")[0] for ln in
               self.s.take_output().decode("latin-1").splitlines()]
        apply_pending(self.eng, self.s.take_pending(), "bsd")
        self.t += 4.0
        self.eng.step(self.t, self.plant.sensors())
        return out


LONG = "a" * 300


@pytest.mark.parametrize("body, reply", [
    # the three sentences
    ("FR," + LONG, "$ER,file not found,aaaa"),
    ("FW," + LONG, "$ER,bad file name,aaaa"),
    ("MD," + "9" * 400 + "," + "9" * 400, "$ER,bad MD,9999"),
    ("SW,2:1e30,3:-1e30", "$ER,value refused,2 u_mission_param_c: goto_wpt wpt_x: 1e+30"),
    # paths that leave the card
    ("FR,../../etc/passwd", "$ER,file not found,../../etc/passwd"),
    ("FR,/etc/passwd", "$ER,file not found,/etc/passwd"),
    ("FR,passwd,/etc", "$ER,file not found,passwd"),
    ("FR,passwd,../../../../../etc", "$ER,file not found,passwd"),
    ("FR,..\\..\\etc\\passwd", "$ER,file not found"),
    ("FR,x," + LONG, "$ER,file not found,x"),
    ("FW,x,/tmp", "$ER,bad file name"),
    ("FW,x,../..", "$ER,bad file name"),
    ("FW,../x", "$ER,bad file name"),
    ("LS,/etc", "$ER,no such directory,/etc"),
    ("LS,../../..", "$ER,no such directory,../../.."),
    ("LS," + LONG, "$ER,no such directory"),
    # numbers: huge, inf, nan, Python-only syntax, out-of-range indices
    ("MD,-1,1", "$ER,bad MD"),
    ("MD,2147483648,1", "$ER,bad MD"),
    ("MD,1_0,1", "$ER,bad MD"),
    ("MD,1", "$ER,bad MD"),
    ("MD,1,2,3", "$ER,bad MD"),
    ("SW,0:1e400", "$ER,bad SW pair,0:1e400"),
    ("SW,0:inf", "$ER,bad SW pair,0:inf"),
    ("SW,0:nan", "$ER,bad SW pair,0:nan"),
    ("SW,0:1_0", "$ER,bad SW pair,0:1_0"),
    ("SW,0: 5", "$ER,bad SW pair,0: 5"),
    ("SW," + "9" * 400 + ":1", "$ER,bad SW pair"),
    ("SW,-1:1", "$ER,unknown index,-1"),
    ("SW,64:1", "$ER,unknown index,64"),
    # values the mission cannot fly: as the b_args that read them, or by the sensor's unit
    ("SW,0:1e9", "$ER,value refused,0 u_mission_param_a: yo d_target_depth: 1e+09"),
    ("SW,3:9100", "$ER,value refused,3 u_mission_param_d: goto_wpt wpt_y: latitude 9100"),
    ("SW,2:-7075", "$ER,value refused,2 u_mission_param_c: goto_wpt wpt_x: longitude"),
    ("SW,4:1e300", "$ER,value refused,4 sci_generic_a: 1e+300 overflows float32"),
    ("SW,4:2e10", "$ER,value refused,4 sci_generic_a: 2e+10 is beyond"),
    ("SW,4:1e39", "$ER,value refused,4 sci_generic_a: 1e+39 overflows float32"),
    ("SW,5:300", "$ER,value refused,5 sci_wants_surface: 300 does not fit int8"),
    ("SW,5:-129", "$ER,value refused,5 sci_wants_surface: -129 does not fit int8"),
])
def test_hostile_sentence_is_answered_and_the_mission_flies_on(tmp_path, body, reply):
    g = Glider(tmp_path)
    before = dict(g.eng.s)
    out = g.send(body)
    assert any(ln.startswith(reply) for ln in out), out
    assert any(level == "warning" and text.startswith("rejected:") for level, text in g.log)
    assert g.s.take_pending() == [] and g.s.upload is None
    for k in ("u_mission_param_a", "u_mission_param_b", "u_mission_param_c",
              "u_mission_param_d", "sci_generic_a", "u_mission_mode"):
        assert g.eng.s.get(k) == before.get(k), k                  # nothing was applied
    assert g.eng.running and g.eng.result is None
    out = g.send("SW,0:15,2:-7041.5,3:4133.25", "MD,1,1")        # good values still count
    assert not any(ln.startswith("$ER") for ln in out), out
    assert (g.eng.s["u_mission_param_a"], g.eng.s["u_mission_param_c"],
            g.eng.s["u_mission_param_d"], g.eng.s["u_mission_mode"]) == \
        (15.0, -7041.5, 4133.25, 1.0)
    assert g.eng.running and g.eng.result is None


def test_symlinks_on_the_card_do_not_lead_out_of_it(tmp_path):
    card = tmp_path / "card"
    shutil.copytree(EXAMPLES / "bsd_card", card)
    secret = tmp_path / "secret.txt"
    secret.write_text("not for the backseat\n")
    os.symlink(secret, card / "science" / "config" / "leak.txt")
    os.symlink(tmp_path, card / "up")
    os.symlink(card / "science", card / "sci")                  # inside the card: fine
    (tmp_path / "science").mkdir()
    os.symlink(tmp_path, tmp_path / "science" / "logs")         # $FW's default folder
    g = Glider(tmp_path, card)
    assert g.send("FR,leak.txt") == ["$ER,file not found,leak.txt", "$FI"]
    assert g.send("FR,secret.txt,up") == ["$ER,file not found,secret.txt", "$FI"]
    assert g.send("LS,up") == ["$ER,no such directory,up"]
    assert g.send("FR,extctl.ini,sci/config")[0].startswith("$FI,")
    g.s.download = None
    assert g.send("FW,x.txt")[0].startswith("$ER,bad file name")
    assert not (tmp_path / "x.txt").exists()


def test_card_and_disk_trouble_is_an_er(tmp_path):
    g = Glider(tmp_path)
    (tmp_path / "science" / "logs" / "taken").mkdir(parents=True)   # a folder of that name
    out = g.send("FW,taken", "FO," + base64.b64encode(b"x").decode(), "FC")
    assert out[0] == "$NEXT" and out[1].startswith("$ER,cannot write file,taken: Is a directory")
    assert any("Is a directory" in text for _, text in g.log)
    assert g.eng.running


def test_files_larger_than_the_limit_are_refused(tmp_path, monkeypatch):
    monkeypatch.setattr(extctl, "MAX_FILE", 300)
    g = Glider(tmp_path)
    chunk = "FO," + base64.b64encode(b"x" * 192).decode()
    out = g.send("FW,big.txt", chunk, chunk, "FC")
    assert out == ["$NEXT", "$ER,file too large: upload dropped", "$ER,FC without FW"]
    assert not (tmp_path / "science" / "logs" / "big.txt").exists()
    assert g.send("FR,extctl.ini") == ["$ER,file too large,extctl.ini", "$FI"]  # 800 bytes


@pytest.mark.parametrize("value, unit, ok", [
    (1.0, "X", True), (float("inf"), "X", False), (float("nan"), "m", False),
    (1.9e9, "sec", True), (1.0e11, "sec", False), (1.0e7, "m", True), (3.0e7, "m", False),
    (-3.0, "rad", True), (13.0, "rad", False), (300.0, "byte", False),
])
def test_check_value_limits(value, unit, ok):
    assert (check_value(value, unit) is None) == ok


def test_check_write_follows_the_args_that_read_a_parameter():
    m = load_mission(MISSION, profile="bsd")
    s = {}
    assert check_write(m, "u_mission_param_d", 4133.3483, s) is None
    assert "minutes 61" in check_write(m, "u_mission_param_d", 4161.0, s)
    assert "mode word" in check_write(m, "u_mission_mode", 2.0 ** 40, s)
    assert "mode word" in check_write(m, "u_mission_mode", 1.5, s)
    assert check_write(m, "u_mission_mode", 3.0, s) is None
    # an unreferenced parameter: only its own unit's limits
    assert check_write(m, "u_mission_param_x", 1.0e9, s) is None
    assert check_write(m, "u_mission_param_x", -math.inf, s)


def test_angles_are_checked_in_the_mode_they_are_flown(tmp_path):
    """d_pitch_value is a pitch (rad) under d_use_pitch 3 and a battery position under 1 (spec
    12.2); heading_value is an angle in every use_heading mode (11.9). Before, a servoed pitch
    of 1e9 rad was flown as c_pitch 1e9."""
    mi = MISSION.read_text().replace("d_pitch_value(X)       -0.4538",
                                     "d_pitch_value(X)       1000004")
    mi = mi.replace("behavior: prepare_to_dive", """behavior: set_heading
    b_arg: use_heading(enum)     1
    b_arg: heading_value(X) 1000005
    b_arg: start_when(enum)     15
    b_arg: stop_when(enum)      15
    b_arg: when_secs(sec)        4
behavior: prepare_to_dive""")
    (tmp_path / "missions").mkdir()
    (tmp_path / "missions" / "angles.mi").write_text(mi)
    m = load_mission(tmp_path / "missions" / "angles.mi", profile="bsd")
    s = {}
    assert check_write(m, "u_mission_param_e", -0.5, s) is None
    assert "pitch 2 rad is beyond +-pi/2 (use_pitch 3)" in check_write(m, "u_mission_param_e",
                                                                     2.0, s)
    assert "pitch 1e+09 rad" in check_write(m, "u_mission_param_e", 1.0e9, s)
    assert check_write(m, "u_mission_param_f", 3.0, s) is None
    assert "set_heading heading_value: 20 is beyond +-12.5664 rad" in check_write(
        m, "u_mission_param_f", 20.0, s)


def test_new_waypoint_units_are_checked_against_the_current_target(tmp_path):
    """A backseat switching goto_wpt from LMC metres to DDMM (wpt_units by reference) with a
    target of 5000 m east would aim at longitude 50 deg 00 min: fine; 7075 m is minutes 75."""
    mi = MISSION.read_text().replace("wpt_units(enum)        2", "wpt_units(enum)  1000004")
    (tmp_path / "missions").mkdir()
    (tmp_path / "missions" / "units.mi").write_text(mi)
    m = load_mission(tmp_path / "missions" / "units.mi", profile="bsd")
    s = {"u_mission_param_c": 5000.0, "u_mission_param_d": 3000.0, "u_mission_param_e": 0.0}
    assert check_write(m, "u_mission_param_e", 2.0, s) is None
    s["u_mission_param_c"] = 7075.0
    assert "with wpt_units 2, wpt_x longitude 7075: minutes 75" in \
        check_write(m, "u_mission_param_e", 2.0, s)
    assert check_write(m, "u_mission_param_e", 0.0, s) is None
    assert "not one of the codes" in check_write(m, "u_mission_param_e", 7.0, s)
