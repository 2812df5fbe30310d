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
MISSION = load_mission(EXAMPLES / "bsd_card" / "missions" / "bsd_yo.mi", profile="bsd")
EXTCTL = load_extctl_ini(INI)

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
    idx = st.sampled_from(["0", "1", "2", "3", "4", "5", "6", "13", "14", "64", "-1", "99",
                           "9" * 30, "x", ""])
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
    (root / "secret.txt").write_text("outside the card\n")
    os.symlink(root, root / "card" / "up")                   # a link out of the card
    (root / "out" / "science").mkdir(parents=True)
    return root


def _files(root: Path) -> set[str]:
    return {str(p.relative_to(root)) for p in root.rglob("*")
            if not p.relative_to(root).parts[0] == "out" and "up" not in p.parts}


@FUZZ
@given(st.lists(sentence(), min_size=1, max_size=6))
def test_no_backseat_sentence_escapes_or_stops_the_engine(card, sentences):
    before = _files(card)
    eng = SlocumEngine(MISSION, origin_latlon=ORIGIN)
    s = ExtctlSession(EXTCTL, card_root=card / "card", write_root=card / "out" / "science",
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
    for k in ("u_mission_param_a", "u_mission_param_b", "u_mission_param_c",
              "u_mission_param_d", "u_mission_mode"):
        assert math.isfinite(eng.s[k]), k
    assert _files(card) == before                             # nothing outside out/ changed
    for p in (card / "out").rglob("*"):
        assert p.resolve().is_relative_to((card / "out").resolve())
    # the engine flies on and a good value still reaches it
    s.feed(frame("SW,0:14.5"))
    apply_pending(eng, s.take_pending(), "bsd")
    eng.step(t + 4.0, plant.sensors())
    assert eng.s["u_mission_param_a"] == 14.5
    assert eng.stepped
