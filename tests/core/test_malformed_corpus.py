"""A malformed-input corpus through every reading command (issue 23): each case is a shipped
file with a few seeded byte edits, made here by a generator (not hand-listed). Whatever a case
holds, the command exits 0 (the edit left a valid file) or 2 with one line naming the file
(a lint: every line names it), never a traceback; and a good share of the cases are refused."""

from __future__ import annotations

import random
import shutil
from pathlib import Path

import numpy as np
import pytest

from augdrake.cli.main import main

MISSIONS = Path(__import__("augdrake.missions", fromlist=["_"]).__path__[0])
TESTS = Path(__file__).resolve().parents[1]
SPICE = [b",", b":", b" ", b"\n", b"-", b"'", b"[", b"{", b"1e400", b"nan", b"-inf", b"abc",
         b"\x00", b"\x1c", b"\xff", b"\xe9", b"!!int", b"1e308", b"-1"]


def corpus(source: bytes, n: int, seed: int) -> list[bytes]:
    """``n`` variants of ``source``: each 1-3 edits (insert, delete, replace a number, cut) at
    positions drawn from one seeded generator, so the corpus is the same in every run."""
    rng = random.Random(seed)
    out = []
    for _ in range(n):
        data = bytearray(source)
        for _ in range(rng.randint(1, 3)):
            i = rng.randrange(len(data) + 1)
            op = rng.choice(["insert", "delete", "number", "cut"])
            piece = rng.choice(SPICE)
            if op == "insert":
                data[i:i] = piece
            elif op == "delete":
                del data[i:i + rng.randint(1, 30)]
            elif op == "number":            # the next number on or after i becomes the piece
                j = next((k for k in range(i, len(data)) if chr(data[k]).isdigit()), None)
                if j is not None:
                    k = j
                    while k < len(data) and (chr(data[k]).isdigit() or data[k] in b".e-"):
                        k += 1
                    data[j:k] = piece
            else:
                del data[max(i, 1):]
        out.append(bytes(data))
    return out


def _flight_csv(n=60) -> bytes:
    rows = ["time,sci_water_pressure,m_pitch,m_battpos,m_ballast_pumped,m_fin,rho_insitu"]
    rows += [f"{1.0e9 + 2 * i:.1f},{0.1 + 0.02 * i:.3f},-0.4,0.3,-230,0.0,1025.0"
             for i in range(n)]
    return ("\n".join(rows) + "\n").encode()


def _yo_csv(n=400) -> bytes:
    """A steady 0-30 m yo at 0.15 m/s, 2 s samples: a record calibrate can fit."""
    rows = ["time,sci_water_pressure,m_pitch,m_battpos,m_ballast_pumped,m_fin,rho_insitu"]
    for i in range(n):
        leg, t = divmod(2 * i, 200)
        down = leg % 2 == 0
        z = 0.15 * (t if down else 200 - t)
        rows.append(f"{1.0e9 + 2 * i:.1f},{z / 10:.4f},{-0.45 if down else 0.45},"
                    f"{0.3 if down else -0.3},{-230 if down else 230},0.0,1025.0")
    return ("\n".join(rows) + "\n").encode()


def _sweep(tmp_path) -> bytes:
    """A 2x2x2 grid over the default scenario, which sits beside the sweep in the card."""
    shutil.copy(MISSIONS / "default.yaml", tmp_path / "card" / "default.yaml")
    return (b"# a seed, current and drag sweep\nscenario: default.yaml\nmode: grid\n"
            b"parameters:\n  seed: [1, 2]\n  current_scale: [0.5, 1.0]\n"
            b"  vehicle.flight_model.cd0: [0.1, 0.2]\n")


def _dba(tmp_path) -> bytes:
    from augdrake.io.dba import DbaWriter
    names = ["m_present_time", "m_depth", "m_lat", "m_lon", "m_pitch"]
    p = tmp_path / "src.dba"
    with DbaWriter(p, names, ["timestamp", "m", "lat", "lon", "rad"], mission_name="t.mi",
                   glider="unit_097") as w:
        for i in range(30):
            w.write_row([1618066320.0 + 4 * i, 0.5 * i, 4132.7, -7041.3, -0.4])
    return p.read_bytes()


# command -> (the file it reads, made from what; argv around the file; cases)
COMMANDS = {
    "mission check": ("bb_yo.mi", lambda tmp: (MISSIONS / "buzzards_bay/missions/bb_yo.mi")
                      .read_bytes(), lambda p: ["mission", "check", str(p), "--mafiles",
                                               str(p.parent.parent / "mafiles")], 8),
    "scenario check": ("default.yaml", lambda tmp: (MISSIONS / "default.yaml").read_bytes(),
                       lambda p: ["scenario", "check", str(p)], 4),
    "currents predict": ("stations.yaml", lambda tmp: (
        TESTS / "data/tidal/harmonic_current_stations.yaml").read_bytes(),
        lambda p: ["currents", "predict", str(p), "ACT1616_1", "--start",
                   "2021-04-10T00:00:00Z", "--hours", "2", "--json"], 8),
    "validate": ("flight.csv", lambda tmp: _flight_csv(),
                 lambda p: ["validate", str(p), "--vehicle", "field", "--mode", "kinematic",
                            "--json"], 6),
    "calibrate": ("yo.csv", lambda tmp: _yo_csv(),
                  lambda p: ["calibrate", str(p), "--out", str(p.with_suffix(".yaml"))], 6),
    "batch --check": ("sweep.yaml", _sweep, lambda p: ["batch", str(p), "--check"], 8),
    "og1": ("log.dba", _dba, lambda p: ["og1", str(p), "-o", str(p.with_suffix(".nc"))], 8),
    "linearize": ("vehicle.yaml", lambda tmp: (
        Path(__import__("augdrake.vehicles.data", fromlist=["_"]).__path__[0]) /
        "field.yaml").read_bytes(), lambda p: ["linearize", str(p), "--json"], 6),
}


@pytest.mark.parametrize("command", list(COMMANDS))
def test_every_malformed_case_exits_0_or_2_with_one_line(command, tmp_path, capsys):
    name, make, argv, n = COMMANDS[command]
    work = tmp_path / "card"
    shutil.copytree(MISSIONS / "buzzards_bay", work / "buzzards_bay")
    (work / "buzzards_bay" / "missions").mkdir(exist_ok=True)
    source = make(tmp_path)
    codes = []
    for k, text in enumerate(corpus(source, n, seed=sum(map(ord, command)))):
        # the mission sits in its card (its mafiles beside), the scenario beside its card
        folder = work / "buzzards_bay" / "missions" if name.endswith(".mi") else work
        p = folder / f"case{k}_{name}"
        p.write_bytes(text)
        code = main(argv(p))
        err = capsys.readouterr().err.strip()
        assert code in (0, 2), (command, k, code, err)
        assert "Traceback" not in err
        if code == 2:
            lines = [ln for ln in err.splitlines() if "error" in ln]
            # a lint lists every problem it finds; any other command stops at the first
            assert lines and (len(lines) == 1 or command == "mission check"), (command, k, err)
            assert all(p.name in ln for ln in lines), (command, k, err)
        codes.append(code)
    # edits in comments or in what the command does not read leave a valid file: at least a
    # quarter of each corpus must still be refused, so the errors are exercised
    assert np.mean(np.array(codes) == 2) >= 0.25, codes
