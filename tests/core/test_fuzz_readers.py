"""Property-based fuzzing of the readers (issue 23): whatever bytes a user's file holds, a
reader returns a value or raises InputError naming the file; never another exception, never a
hang. Examples are derived from the shipped files by byte-level mutation, seeded
(``derandomize``) so CI sees the same cases every run, and bounded in number."""

from __future__ import annotations

import shutil
import sys
from pathlib import Path

import pytest

hypothesis = pytest.importorskip("hypothesis", reason="hypothesis is in the test extra")
from hypothesis import given  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from fuzzing import FUZZ, mutated  # noqa: E402

from augdrake.errors import InputError  # noqa: E402

MISSIONS = Path(__import__("augdrake.missions", fromlist=["_"]).__path__[0])
TIDE = MISSIONS / "buzzards_bay" / "data" / "ACT1951_1_Annual_2021.csv"


def _only_input_errors(read, path: Path):
    try:
        read(path)
    except InputError as e:
        assert e.file is None or Path(e.file).name == path.name or str(path) in e.message
        assert "\n" not in e.one_line()


SCENARIO = (MISSIONS / "default.yaml").read_bytes()


@pytest.fixture(scope="module")
def scenario_dir(tmp_path_factory):
    d = tmp_path_factory.mktemp("fuzz_scenario")
    shutil.copytree(MISSIONS / "buzzards_bay", d / "buzzards_bay")
    return d


@FUZZ
@given(mutated(SCENARIO))
def test_scenario_loader_never_tracebacks(scenario_dir, text):
    from augdrake.scenario import load_scenario
    p = scenario_dir / "fuzzed.yaml"
    p.write_bytes(text)
    _only_input_errors(load_scenario, p)


# The first ~80 events: long enough for every kind of row, short enough to be quick.
TIDE_HEAD = b"".join(TIDE.read_bytes().splitlines(keepends=True)[:80])


@FUZZ
@given(mutated(TIDE_HEAD))
def test_tide_table_reader_never_tracebacks(tmp_path, text):
    from augdrake.environment.tidal import EventTide, read_event_table
    p = tmp_path / "fuzzed.csv"
    p.write_bytes(text)

    def read(path):
        import warnings
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            ev = read_event_table(path)
            tide = EventTide(ev, source=str(path))
            for e in ev[:: max(1, len(ev) // 8)]:
                assert abs(tide.speed_major(e.t)) <= 12.0
    _only_input_errors(read, p)


def _flight_csv() -> bytes:
    rows = ["time,sci_water_pressure,m_pitch,m_battpos,m_ballast_pumped,m_fin,rho_insitu"]
    rows += [f"{1.0e9 + i:.1f},{0.1 + 0.01 * i:.3f},-0.4,0.3,-230,0.0,1025.0" for i in range(40)]
    return ("\n".join(rows) + "\n").encode()


@FUZZ
@given(mutated(_flight_csv()))
def test_flight_csv_reader_never_tracebacks(tmp_path, text):
    import warnings

    import numpy as np

    from augdrake.io.flightdata import read_flight_csv
    p = tmp_path / "fuzzed.csv"
    p.write_bytes(text)

    def read(path):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            d = read_flight_csv(path)
        assert np.all(np.isfinite(d.time)) and np.all(np.diff(d.time) > 0)
    _only_input_errors(read, p)


@FUZZ
@given(st.text(alphabet=st.characters(blacklist_categories=("Cs",)), max_size=200))
def test_yaml_loader_never_tracebacks_on_any_text(text):
    from augdrake.config import loads_yaml
    try:
        loads_yaml(text, "fuzz.yaml")
    except InputError as e:
        assert e.file == "fuzz.yaml"
