"""Malformed scenario text: every case is one line naming file and line, exit status 2, never a
traceback (issue 23). The scenario is the shipped default with one edit."""

import subprocess
import sys

import pytest

from augdrake.config import loads_yaml
from augdrake.errors import InputError
from augdrake.scenario import load_scenario

MISSIONS = __import__("augdrake.missions", fromlist=["_"]).__path__[0]
DEFAULT = open(f"{MISSIONS}/default.yaml", encoding="utf-8").read()


def scenario(tmp_path, old: str, new: str | bytes, name="bad.yaml"):
    """The default scenario with ``old`` replaced by ``new``, written beside a copy of its
    mission folder so its relative paths still resolve."""
    import shutil
    shutil.copytree(f"{MISSIONS}/buzzards_bay", tmp_path / "buzzards_bay", dirs_exist_ok=True)
    assert old in DEFAULT
    text = DEFAULT.encode()
    new = new if isinstance(new, bytes) else new.encode()
    p = tmp_path / name
    p.write_bytes(text.replace(old.encode(), new, 1))
    return p


def line_of(p, needle: bytes) -> int:
    return next(i for i, ln in enumerate(p.read_bytes().splitlines(), 1) if needle in ln)


CASES = [
    # (replace, with, the line's marker, expected message fragment)
    ("name: default", b"name: d\xe9faut", b"name: d", "not UTF-8 text: byte 0xe9 at column 8"),
    ("# The built-in", "# a\x1cb The built-in", b"# a", "control character U+001C"),
    ("seed: 1", "seed: !!int 1.5", b"seed:", "cannot read '1.5' as int"),
    ("seed: 1", "seed: !!int", b"seed:", "cannot read '' as int"),
    ("seed: 1", "? [a, b]\n: 1", b"? [a", "a key must be a plain value"),
    ("seed: 1", "seed: " + "[" * 20000 + "]" * 20000, b"seed:", "nested deeper than 64 levels"),
    ("duration_s: 3600", "duration_s: 1.0e+300", b"duration_s:", "duration_s: must be <="),
    ("- name: glider1", "- name: \"glider\\0one\"", b"- name:", "is not a vehicle name"),
    ("- name: glider1", "- name: ..", b"- name:", "'..' is not a vehicle name"),
    ("- name: glider1", "- name: ../escape", b"- name:", "is not a vehicle name"),
    ("heading_deg: 0.0}", "heading_deg: 1.0e300}", b"heading_deg", "start.heading_deg: must be <= 360"),
    ("east_m: 0.0,", "east_m: -1e40,", b"east_m", "start.east_m: must be >= -10000000"),
]


@pytest.mark.parametrize("old,new,marker,fragment", CASES,
                         ids=[c[3].split(":")[0][:30] for c in CASES])
def test_malformed_scenario_is_one_located_error(tmp_path, old, new, marker, fragment):
    p = scenario(tmp_path, old, new)
    with pytest.raises(InputError) as e:
        load_scenario(p)
    msg = e.value.one_line()
    assert fragment in msg
    assert msg.startswith(f"{p}:{line_of(p, marker)}:"), msg


@pytest.mark.parametrize("old,new,marker,fragment", CASES[:3] + CASES[7:8],
                         ids=["utf8", "control", "int", "nul"])
def test_scenario_check_cli_exit_2_no_traceback(tmp_path, old, new, marker, fragment):
    p = scenario(tmp_path, old, new)
    r = subprocess.run([sys.executable, "-m", "augdrake.cli.main", "scenario", "check", str(p)],
                       capture_output=True, text=True)
    assert r.returncode == 2, r.stderr
    assert "Traceback" not in r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and fragment in lines[0] and f"{p}:" in lines[0]


def test_yaml_12_exponent_numbers_are_numbers(tmp_path):
    # PyYAML (YAML 1.1) would read these as strings and the field as "expected a number".
    assert loads_yaml("a: 1.0e6\nb: 1e-3\nc: 2E+2\nd: -3.5e2\ne: 1_000.5e1") == \
        {"a": 1.0e6, "b": 1e-3, "c": 200.0, "d": -350.0, "e": 10005.0}
    p = scenario(tmp_path, "  bathymetry: {}", "  water_density_kg_m3: 1.025e3\n  bathymetry: {}")
    assert load_scenario(p).environment.water_density_kg_m3 == 1025.0
    # Strings that only look numeric stay strings.
    assert loads_yaml("a: 1e\nb: e5\nc: '1.0e6'") == {"a": "1e", "b": "e5", "c": "1.0e6"}


def test_bad_byte_in_a_tide_table_names_its_line(tmp_path):
    from augdrake.environment.tidal import read_event_table
    table = tmp_path / "table.csv"
    src = open(f"{MISSIONS}/buzzards_bay/data/ACT1951_1_Annual_2021.csv", "rb").read()
    rows = src.splitlines(keepends=True)
    rows[5] = rows[5][:3] + b"\xff" + rows[5][3:]
    table.write_bytes(b"".join(rows))
    with pytest.raises(InputError) as e:
        read_event_table(table)
    assert e.value.one_line().startswith(f"{table}:6: not UTF-8 text: byte 0xff at column 4")
