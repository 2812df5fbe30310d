"""Property-based fuzzing of the extctl codec/engine boundary (issue 23): whatever valid-looking
sentences a backseat sends (every type the glider accepts, with hostile fields), no exception
escapes the session or the engine, every reply is a well-formed sentence, nothing is written or
read outside the card folders, and the engine still steps and takes good values afterwards.
Seeded (``derandomize``) so CI sees the same cases every run, and bounded in number."""

from __future__ import annotations

import math
import os
import shutil
import sys
from pathlib import Path

import pytest

hypothesis = pytest.importorskip("hypothesis", reason="hypothesis is in the test extra")
from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

sys.path.insert(0, str(Path(__file__).parent))
sys.path.insert(0, str(Path(__file__).parents[1] / "slocum"))
from bsd_sim import EXAMPLES, INI  # noqa: E402
from glider_plant import CrudePlant  # noqa: E402

from augdrake.backseat import apply_pending  # noqa: E402
from augdrake.slocum.engine import SlocumEngine  # noqa: E402
from augdrake.slocum.extctl import (ExtctlSession, Sentence, frame, load_extctl_ini,  # noqa: E402
                                    parse_line)
from augdrake.slocum.mission import load_mission  # noqa: E402
from augdrake.slocum.sane import check_write  # noqa: E402

FUZZ = settings(max_examples=int(os.environ.get("AUGDRAKE_FUZZ_EXAMPLES", 100)), deadline=None,
                derandomize=True, database=None,
                suppress_health_check=[HealthCheck.function_scoped_fixture,
                                       HealthCheck.too_slow])

ORIGIN = (41.545, -70.69)
# bsd_yo.mi with more of it steered by reference: the pitch, the waypoint units and a mode-bit
# heading, so that the backseat reaches every kind of argument the checks know
_MI = (EXAMPLES / "bsd_card" / "missions" / "bsd_yo.mi").read_text() \
    .replace("d_pitch_value(X)       -0.4538", "d_pitch_value(X)       1000004") \
    .replace("wpt_units(enum)        2", "wpt_units(enum)  1000005") \
    .replace("behavior: prepare_to_dive", """behavior: set_heading
    b_arg: use_heading(enum)     1
    b_arg: heading_value(X) 1000006
    b_arg: start_when(enum)     15
    b_arg: stop_when(enum)      15
    b_arg: when_secs(sec)        2
behavior: prepare_to_dive""").replace("sensor: u_mission_param_d(X)   4133.3483", """\
sensor: u_mission_param_d(X)   4133.3483
sensor: u_mission_param_e(X)     -0.4538
sensor: u_mission_param_f(X)           2
sensor: u_mission_param_g(X)      1.5708""")
# indices: mp 0-6 (u_mission_param_a..g), 7 u_mission_mode, os 8-9, is 10-17
_INI = INI.read_text().replace("u_mission_param_d            # 3  waypoint latitude (DDMM)",
                               "u_mission_param_d\nu_mission_param_e\nu_mission_param_f\n"
                               "u_mission_param_g\nu_mission_mode")
PARAMS = [f"u_mission_param_{c}" for c in "abcdefg"] + ["u_mission_mode"]

# Numbers as a backseat might spell them: huge, tiny, inf/nan words, Python-only syntax, and
# magnitudes that are legal for one sensor and absurd for another.
_NUMBERS = ["0", "-0", "1", "-1", "11", "60", "127", "128", "255", "2147483647", "2147483648",
            "-7041.6877", "4133.3483", "9000", "9100", "18000", "4161", "1e30", "-1e30",
            "1e308", "1e309", "1e-320", "inf", "-inf", "nan", "NaN", "1_000", " 5", "0x10",
            "9" * 25, "9" * 400, "1e99999", ".5", "5.", "+3", "--3", "", "e", "1e"]
_NAMES = ["extctl.ini", "EXTCTL.INI", "proglets.dat", "bsd_yo.mi", "nothere.txt", "..",
          "../..", "../../etc/passwd", "/etc/passwd", "/etc", "..\\..\\x", "a" * 300,
          "config", "science/config", "missions", "logs", "*", "*.mi", "[", "up", "x.txt",
          "secret.txt", "sub/deep/x.txt", "./x", "", "a/../../b"]
_B64 = ["aGVsbG8=", "###", "", "YWJj", "=", "QUJD" * 60]


def _pair():
    idx = st.integers(0, 18).map(str) | st.sampled_from(["64", "-1", "99", "9" * 30, "x", ""])
    return st.builds(lambda i, sep, v: f"{i}{sep}{v}", idx, st.sampled_from([":", "", "::"]),
                     st.sampled_from(_NUMBERS) | st.floats(allow_nan=True).map(repr))


_FIELD = {
    "SW": _pair(),
    "MD": st.sampled_from(_NUMBERS) | st.integers(-2 ** 70, 2 ** 70).map(str),
    "FR": st.sampled_from(_NAMES), "FW": st.sampled_from(_NAMES), "LS": st.sampled_from(_NAMES),
    "FO": st.sampled_from(_B64), "GO": st.sampled_from(_NAMES), "FC": st.sampled_from(_NAMES),
    "TXT": st.text(st.characters(min_codepoint=32, max_codepoint=126), max_size=40),
}


@st.composite
def sentence(draw) -> bytes:
    kind = draw(st.sampled_from(sorted(_FIELD) + ["XY", "HI", "SD", "ER", "sw", "md"]))
    fields = draw(st.lists(_FIELD.get(kind.upper(), _FIELD["TXT"]), max_size=5))
    body = ",".join([kind] + fields)
    # mostly valid frames (to reach the handlers), sometimes raw bytes
    if draw(st.integers(0, 9)) == 0:
        return body.encode("latin-1") + b"\r\n"
    return frame(body)


@pytest.fixture(scope="module")
def card(tmp_path_factory):
    root = tmp_path_factory.mktemp("fuzz_extctl")
    shutil.copytree(EXAMPLES / "bsd_card", root / "card")
    (root / "card" / "missions" / "fuzz.mi").write_text(_MI)
    (root / "card" / "science" / "config" / "extctl.ini").write_text(_INI)
    (root / "secret.txt").write_text("outside the card\n")
    os.symlink(root, root / "card" / "up")                   # a link out of the card
    (root / "out" / "science").mkdir(parents=True)
    return root


_MISSIONS = {}


def _mission(card: Path):
    if card not in _MISSIONS:
        m = load_mission(card / "card" / "missions" / "fuzz.mi", profile="bsd")
        refs = {av.ref for b in m.behaviors for av in b.args.values() if av.ref}
        assert refs == set(PARAMS[:7]), refs              # every parameter steers something
        _MISSIONS[card] = m
    return _MISSIONS[card]


def _files(root: Path) -> set[str]:
    return {str(p.relative_to(root)) for p in root.rglob("*")
            if not p.relative_to(root).parts[0] == "out" and "up" not in p.parts}


@FUZZ
@given(st.lists(sentence(), min_size=1, max_size=6))
def test_no_backseat_sentence_escapes_or_stops_the_engine(card, sentences):
    before = _files(card)
    mission = _mission(card)
    eng = SlocumEngine(mission, origin_latlon=ORIGIN)
    ini = load_extctl_ini(card / "card" / "science" / "config" / "extctl.ini")
    assert [e.name for e in ini.entries[:8]] == PARAMS
    s = ExtctlSession(ini, card_root=card / "card", write_root=card / "out" / "science",
                      check=lambda n, v: check_write(eng.mission, n, v, eng.s))
    plant = CrudePlant(*ORIGIN)
    eng.step(0.0, plant.sensors())
    t = 0.0
    for data in sentences:
        s.feed(data)
        s.tick()
        apply_pending(eng, s.take_pending(), "bsd")
        t += 4.0
        eng.step(t, plant.sensors())
        for line in s.take_output().decode("latin-1").splitlines():
            assert isinstance(parse_line(line), Sentence), line    # replies are well formed
    for k in PARAMS:
        assert math.isfinite(eng.s[k]), k
    assert all(math.isfinite(eng.s[k]) for k in ("c_pitch", "c_heading", "c_battpos", "c_fin"))
    assert _files(card) == before                             # nothing outside out/ changed
    for p in (card / "out").rglob("*"):
        assert p.resolve().is_relative_to((card / "out").resolve())
    # the engine flies on and a good value still reaches it
    s.feed(frame("SW,0:14.5"))
    apply_pending(eng, s.take_pending(), "bsd")
    eng.step(t + 4.0, plant.sensors())
    assert eng.s["u_mission_param_a"] == 14.5
    assert eng.stepped
