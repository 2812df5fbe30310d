import os
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
# Real data the repository may carry (licences in tests/data/README.md): every clone has them.
TEST_DATA = REPO / "tests" / "data"
# Data it may not carry (GPL flight records and ocean-model files, reference-only vendor
# files) live in one folder outside it, named by AUGDRAKE_SHARED_DATA (default ../shared/data
# beside the clone). Without it the tests that need it are skipped, saying why; CI has it and
# sets AUGDRAKE_REQUIRE_SHARED=1, under which a missing folder fails them and any skipped test
# fails the session (so a CI run has run every test).
SHARED_DATA = Path(os.environ.get("AUGDRAKE_SHARED_DATA", REPO.parent / "shared" / "data"))
REQUIRE_ALL = os.environ.get("AUGDRAKE_REQUIRE_SHARED", "") not in ("", "0")


@pytest.fixture(scope="session")
def shared_data() -> Path:
    if not SHARED_DATA.is_dir():
        why = (f"needs the data folder outside the repository (not redistributable here), not "
               f"found at {SHARED_DATA}; set AUGDRAKE_SHARED_DATA")
        if REQUIRE_ALL:
            pytest.fail(why + " (AUGDRAKE_REQUIRE_SHARED is set)")
        pytest.skip(why)
    return SHARED_DATA


@pytest.fixture(scope="session")
def test_data() -> Path:
    """The data shipped in tests/data (same layout as the shared folder)."""
    return TEST_DATA


TIDE_TABLE = REPO / "missions" / "buzzards_bay" / "data" / "ACT1951_1_Annual_2021.csv"  # 2020-22


@pytest.fixture(scope="session")
def tide_table() -> Path:
    """NOAA ACT1951 current events 2020-2022, shipped with the Buzzards Bay scenario."""
    return TIDE_TABLE


_skipped = []


def pytest_runtest_logreport(report):
    if report.skipped and not hasattr(report, "wasxfail"):
        _skipped.append(report.nodeid)


def pytest_sessionfinish(session, exitstatus):
    if REQUIRE_ALL and _skipped and exitstatus == 0:
        session.exitstatus = pytest.ExitCode.TESTS_FAILED


def pytest_terminal_summary(terminalreporter):
    if REQUIRE_ALL and _skipped:
        terminalreporter.write_line(
            f"AUGDRAKE_REQUIRE_SHARED is set: {len(_skipped)} skipped test(s) fail the run: "
            + ", ".join(_skipped[:10]) + (" ..." if len(_skipped) > 10 else ""), red=True)


@pytest.fixture
def model_grid(tmp_path):
    """``model_grid(lat0, lat1, lon0, lon1, east_mps)``: a one-record HYCOM-style ocean model
    (1-D lat/lon, 0-50 m) with a uniform eastward current, written to tmp_path; its path."""
    def write(lat0, lat1, lon0, lon1, east_mps=0.5, name="model.nc"):
        import numpy as np
        import xarray as xr
        lat, lon = np.linspace(lat0, lat1, 5), np.linspace(lon0, lon1, 7)
        ue = np.full((1, 3, 5, 7), float(east_mps))
        path = tmp_path / name
        xr.Dataset({"water_u": (("time", "depth", "lat", "lon"), ue),
                    "water_v": (("time", "depth", "lat", "lon"), np.zeros_like(ue))},
                   coords={"lat": ("lat", lat, {"units": "degrees_north"}),
                           "lon": ("lon", lon, {"units": "degrees_east"}),
                           "depth": ("depth", [0.0, 20.0, 50.0], {"positive": "down"}),
                           "time": ("time", [0.0], {"units": "hours since 2021-01-01"})}
                   ).to_netcdf(path)
        return path
    return write


TIDE_LAYER = (f"{{type: tide_events, file: {TIDE_TABLE}, flood_toward_deg: 255.0, "
              "ebb_toward_deg: 69.0}")

_YO = """name: {name}
origin: {{lat_deg: 41.535, lon_deg: -70.685}}
start_utc: "{start_utc}"
duration_s: {duration_s}
vehicles:
  - name: glider1
    vehicle: verification
    model: kinematic
    start: {{north_m: 0.0, east_m: 0.0, depth_m: 0.5, heading_deg: 255.0}}
    mission:
      yo:
        dive_to_m: 18.0
        climb_to_m: 3.0
        dive: {{battery_position_m: 0.0091, ballast_volume_m3: 1.576e-4}}
        climb: {{battery_position_m: -0.0095, ballast_volume_m3: -1.576e-4}}
environment:
  current:
    layers:
      - {layer}
simulator: {{integration_scheme: runge_kutta3}}
outputs: {{sample_period_s: 10.0, plots: false, netcdf: false}}
"""


@pytest.fixture
def yo_scenario():
    """``yo_scenario(layer=TIDE_LAYER, start_utc=..., duration_s=240)``: the text of a small
    scenario (a kinematic open-loop yo, 18-3 m, off Woods Hole) in one current layer, by
    default the ACT1951 tide table (2020-2022). ``environment`` is on line 16."""
    def text(layer=TIDE_LAYER, start_utc="2021-04-10T14:52:00Z", duration_s=240,
             name="yo_test"):
        return _YO.format(name=name, start_utc=start_utc, duration_s=duration_s, layer=layer)
    return text
