"""Property-based fuzzing of the Slocum mission readers (issue 23): whatever bytes a .mi or .ma
file holds, ``parse_mission`` returns a Mission whose problems are Diagnostics and
``load_mission`` returns or raises InputError naming a file; a mission that loads flies a few
minutes without an exception. Examples are byte-level mutations of the shipped Buzzards Bay
card and of stock-like lines, seeded (``derandomize``) and bounded in number; then a small
corpus made from the same files by a deterministic generator goes through ``augdrake mission
check`` (exit 0 or 2, never a traceback)."""

from __future__ import annotations

import random
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

pytest.importorskip("hypothesis", reason="hypothesis is in the test extra")
from hypothesis import given  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).parent))
from fuzzing import FUZZ, SPICE, mutated  # noqa: E402
from glider_plant import CrudePlant  # noqa: E402

from augdrake.errors import InputError  # noqa: E402
from augdrake.slocum.engine import SlocumEngine  # noqa: E402
from augdrake.slocum.mission import Diagnostic, load_mission, parse_mission  # noqa: E402

REPO = Path(__file__).resolve().parents[2]
CARD = REPO / "missions" / "buzzards_bay"
MI = CARD / "missions" / "bb_yo.mi"
MAFILES = sorted((CARD / "mafiles").glob("*.ma"))
AUGDRAKE = Path(sys.executable).with_name("augdrake")

# What breaks a mission reader: keywords, tags, units, references and numbers at the edges of
# a double, besides the generic bytes.
MISSION_SPICE = SPICE + [b"b_arg:", b"sensor:", b"behavior:", b"<start:b_arg>", b"<end:b_arg>",
                         b"<start:waypoints>", b"behavior_name=", b"(ft)", b"(deg)", b"1e308",
                         b"-1e308", b"1000000", b"1000023", b"69696969", b"-11", b"e999"]

# Stock-like lines (release-10.5 style), one behavior each, that mutation turns into values
# the engine then has to consume.
STOCK_LIKE = b"""\
behavior: abend
    b_arg: overdepth(m) 22.0
    b_arg: overtime(s) 3600.0
behavior: surface
    b_arg: start_when(enum) 12
    b_arg: end_action(enum) 0
    b_arg: gps_wait_time(s) 120
behavior: goto_wpt
    b_arg: wpt_units(enum) 2
    b_arg: wpt_x(X) -7041.0
    b_arg: wpt_y(X) 4132.5
    b_arg: stop_when(enum) 7
    b_arg: when_wpt_dist(m) 20
behavior: yo
    b_arg: d_target_depth(m) 11
    b_arg: d_target_altitude(m) 3
    b_arg: c_target_depth(m) 2
    b_arg: d_pitch_value(X) -0.4538
    b_arg: c_pitch_value(X) 0.4538
    b_arg: when_utc_timestamp(dtime) -1
behavior: prepare_to_dive
    b_arg: wait_time(s) 60
sensor: u_mission_param_a(X) 4132.0
sensor: c_alt_time(sec) 0
"""


@pytest.fixture(scope="module")
def card(tmp_path_factory):
    d = tmp_path_factory.mktemp("fuzz_card")
    shutil.copytree(CARD / "missions", d / "missions")
    shutil.copytree(CARD / "mafiles", d / "mafiles")
    return d


def _checked(mi: Path) -> object:
    """parse, then load: Diagnostics, or an InputError naming a file; never another exception.
    Returns the loaded mission or None."""
    m = parse_mission(mi)
    for d in m.diagnostics:
        assert isinstance(d, Diagnostic) and "\n" not in d.one_line()
    try:
        loaded = load_mission(mi)
    except InputError as e:
        assert e.file and Path(e.file).parent.parent == mi.parent.parent
        assert "\n" not in e.one_line()
        return None
    return loaded if loaded.behaviors else None


def _fly(m, seconds=240.0):
    """A few minutes of the engine on the crude plant: it must consume every value."""
    eng = SlocumEngine(m, origin_latlon=(41.545, -70.69))
    plant = CrudePlant(41.545, -70.69, water_depth=15.0)
    t = 0.0
    while t <= seconds and eng.running:
        cmds = eng.step(t, plant.sensors())
        plant.advance(cmds, eng.pump_c, eng.cycle_time)
        t += eng.cycle_time


def _restore(card):
    for p in MAFILES:
        shutil.copy(p, card / "mafiles" / p.name)
    shutil.copy(MI, card / "missions" / MI.name)


@FUZZ
@given(mutated(MI.read_bytes(), spice=MISSION_SPICE))
def test_mi_parser_never_tracebacks(card, data):
    _restore(card)
    p = card / "missions" / "bb_yo.mi"
    p.write_bytes(data)
    _checked(p)


_MA = st.sampled_from(MAFILES).flatmap(
    lambda f: st.tuples(st.just(f.name), mutated(f.read_bytes(), spice=MISSION_SPICE)))


@FUZZ
@given(_MA)
def test_ma_parser_never_tracebacks(card, named):
    name, data = named
    _restore(card)
    (card / "mafiles" / name).write_bytes(data)
    _checked(card / "missions" / "bb_yo.mi")


_STOCK_LINES = STOCK_LIKE.split(b"\n")
_VALUE_LINES = [k for k, ln in enumerate(_STOCK_LINES) if re.search(rb"(b_arg|sensor):", ln)]
_NUMBERS = st.sampled_from([0.0, -1.0, -11.0, 1e6, 1e6 + 23, 1e308, -1e308, 5e-324, 69696969.0,
                            4132.0, -7041.0, 9999.99, 1e9]) | st.floats(allow_nan=False,
                                                                         allow_infinity=False)


@st.composite
def _revalued(draw, n_max: int = 3):
    """STOCK_LIKE with up to three values replaced by drawn numbers: the readers accept most of
    them, so the engine has to consume them."""
    lines = list(_STOCK_LINES)
    for _ in range(draw(st.integers(1, n_max))):
        k = draw(st.sampled_from(_VALUE_LINES))
        head, _sep, _old = lines[k].rpartition(b" ")
        lines[k] = head + b" " + repr(draw(_NUMBERS)).encode()
    return b"\n".join(lines)


@FUZZ
@given(_revalued())
def test_loaded_missions_fly_without_exceptions(card, data):
    """What the readers accept the engine consumes: huge, negative and referenced values fly
    (or are refused by an event) for four simulated minutes."""
    _restore(card)
    p = card / "missions" / "stock_like.mi"
    p.write_bytes(data)
    m = _checked(p)
    if m is not None and not any(b.generated_ma for b in m.behaviors):
        _fly(m)


# Profile bsd, every argument a u_mission_param reference (spec 7): what a backseat sends is
# used every cycle, so the engine meets the drawn values in flight, not at load.
ALL_REFERENCES = """behavior: abend
    b_arg: overdepth(m) 1000000
    b_arg: overtime(s) 1000001
behavior: surface
    b_arg: start_when(enum) 1000002
    b_arg: when_secs(sec) 1000003
    b_arg: when_utc_timestamp(dtime) 1000004
    b_arg: c_use_pitch(enum) 1000005
    b_arg: c_pitch_value(X) 1000006
behavior: goto_wpt
    b_arg: wpt_units(enum) 1000007
    b_arg: wpt_x(X) 1000008
    b_arg: wpt_y(X) 1000009
    b_arg: utm_zd(byte) 1000010
    b_arg: utm_zc(byte) 1000011
    b_arg: stop_when(enum) 7
    b_arg: when_wpt_dist(m) 1000012
behavior: yo
    b_arg: d_target_depth(m) 1000013
    b_arg: c_target_depth(m) 1000014
    b_arg: d_use_pitch(enum) 1000015
    b_arg: d_pitch_value(X) 1000016
    b_arg: d_use_bpump(enum) 1000017
    b_arg: d_bpump_value(X) 1000018
    b_arg: d_target_altitude(m) 1000019
    b_arg: d_use_thruster(enum) 1000020
    b_arg: d_thruster_value(X) 1000021
    b_arg: num_half_cycles_to_do(nodim) 1000022
behavior: prepare_to_dive
    b_arg: wait_time(s) 1000023
"""


@FUZZ
@given(st.lists(_NUMBERS | st.sampled_from([1.0, 2.0, 3.0, 5.0, 13.0, 19.0, 5e5, 4.6e6]),
                min_size=24, max_size=24),
       st.lists(st.tuples(st.integers(1, 40), st.integers(0, 23), _NUMBERS), max_size=4))
def test_backseat_parameters_never_crash_the_engine(card, start, later):
    """A backseat may put any finite number in any u_mission_param ($SW refuses only
    non-numbers and non-finite ones): the engine flies, refuses or aborts, never raises."""
    p = card / "missions" / "refs.mi"
    p.write_text(ALL_REFERENCES)
    m = load_mission(p, profile="bsd")
    eng = SlocumEngine(m, origin_latlon=(41.545, -70.69))
    plant = CrudePlant(41.545, -70.69, water_depth=15.0)
    for k, v in enumerate(start):
        eng.put(f"u_mission_param_{chr(ord('a') + k)}", v)
    puts = {cycle: (k, v) for cycle, k, v in later}
    cycle, t = 0, 0.0
    while t <= 160.0 and eng.running:
        if cycle in puts:
            k, v = puts[cycle]
            eng.put(f"u_mission_param_{chr(ord('a') + k)}", v)
        cmds = eng.step(t, plant.sensors())
        plant.advance(cmds, eng.pump_c, eng.cycle_time)
        t += eng.cycle_time
        cycle += 1


# --------------------------------------------------------------------------------------------
# a malformed-input corpus through the CLI

_VALUE = re.compile(rb"(b_arg:\s+\w+\([^)]*\)\s+)(\S+)")
_CORRUPT_VALUES = [b"1e999", b"-1e400", b"nan", b"1e308", b"abc", b"1.5.2", b"0x10", b"-0"]


def _corpus(seed: int = 23, n: int = 16):
    """(file name, bytes) cases: a seeded choice of file and of one corruption each (a value
    replaced, a unit label changed, a line or the header dropped, a tag doubled, the file cut
    or given a non-ASCII byte)."""
    rng = random.Random(seed)
    files = [MI] + MAFILES
    out = []
    for i in range(n):
        f = files[i % len(files)]
        data = f.read_bytes()
        lines = data.split(b"\n")
        kind = rng.choice(["value", "value", "unit", "drop", "tag", "cut", "byte"])
        arg_lines = [k for k, ln in enumerate(lines) if _VALUE.search(ln)]
        if kind in ("value", "unit") and arg_lines:
            k = rng.choice(arg_lines)
            if kind == "value":
                lines[k] = _VALUE.sub(lambda mt: mt.group(1) + rng.choice(_CORRUPT_VALUES),
                                      lines[k], count=1)
            else:
                lines[k] = re.sub(rb"\([^)]*\)", rng.choice([b"(ft)", b"(deg)", b"(min)"]),
                                  lines[k], count=1)
        elif kind == "drop":
            del lines[rng.randrange(len(lines))]
        elif kind == "tag":
            lines.insert(rng.randrange(len(lines)), b"<start:b_arg>")
        elif kind == "cut":
            lines = lines[:rng.randrange(1, len(lines))]
        else:
            k = rng.randrange(len(lines))
            lines[k] = lines[k] + b"\xff\x00"
        out.append((f, b"\n".join(lines)))
    return out


CORPUS = _corpus()
_ERROR_LINE = re.compile(r"^\S+\.m[ia](:\d+)?: error: ")


def _card_with(tmp_path, case):
    f, data = case
    shutil.copytree(CARD / "missions", tmp_path / "missions")
    shutil.copytree(CARD / "mafiles", tmp_path / "mafiles")
    (tmp_path / ("missions" if f.suffix == ".mi" else "mafiles") / f.name).write_bytes(data)
    return tmp_path / "missions" / "bb_yo.mi"


def _assert_clear(rc, text):
    assert rc in (0, 2), text
    assert "Traceback" not in text
    errors = [ln for ln in text.splitlines() if ": error: " in ln]
    assert (rc == 2) == bool(errors), text
    assert all(_ERROR_LINE.match(ln) for ln in errors), errors


def test_mission_check_on_the_corpus(tmp_path, capsys):
    """Every case: exit 0 (the corruption hit a comment or made a legal file) or 2 with
    one-line errors naming the .mi/.ma file; the generator makes real errors in most."""
    from augdrake.cli.main import main
    codes = []
    for i, case in enumerate(CORPUS):
        rc = main(["mission", "check", str(_card_with(tmp_path / str(i), case)), "--quiet"])
        out = capsys.readouterr()
        _assert_clear(rc, out.out + out.err)
        codes.append(rc)
    assert len({d for _, d in CORPUS}) == len(CORPUS) == 16
    assert codes.count(2) >= 8, codes


@pytest.mark.parametrize("i", [2, 8, 10, 14])   # a bad word, -1e400, no header, unclosed block
def test_mission_check_cli_process_on_the_corpus(tmp_path, i):
    """The installed command, as a pilot runs it: no traceback, the exit code of the error."""
    r = subprocess.run([str(AUGDRAKE), "mission", "check", str(_card_with(tmp_path, CORPUS[i])),
                        "--quiet"], capture_output=True, text=True, timeout=120)
    _assert_clear(r.returncode, r.stdout + r.stderr)
    assert r.returncode == 2
