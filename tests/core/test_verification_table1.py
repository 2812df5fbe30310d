"""The paper's Table 1 (spec section 4): positions within 3 %, pitch within 0.5 deg."""

import dataclasses

import pytest

from augdrake import verification as ver
from augdrake.vehicles.params import load_vehicle


@pytest.fixture(scope="module")
def results():
    return ver.run_table1()


@pytest.mark.parametrize("case", ["1", "2", "3", "4", "5"])
def test_case_matches_reference(results, case):
    s, _ = results[case]
    ref = ver.REFERENCE[case]
    ok = ver.within_tolerance(case, s)
    assert all(ok.values()), (s, ref)
    # Peak timing is part of the reference figure too (within a second).
    ref_t = {"1": 11.0, "2": 9.3, "3": 9.5, "4": 11.9, "5": 11.9}[case]
    assert abs(s["pitch_peak_time_s"] - ref_t) < 1.0


def test_case6_qualitative(results):
    s, _ = results["6"]
    assert -40 < s["pitch_min_deg"] < -36 and 54 < s["pitch_max_deg"] < 58
    assert abs(s["x_60_m"] - 11.4) < 0.5 and abs(s["z_60_m"] + 5.3) < 0.3


def test_battery_cases_nearly_mirror(results):
    """Cases 4/5 are mirror images up to the CG lying below the CB (z_g breaks the up/down
    symmetry only weakly)."""
    s4, s5 = results["4"][0], results["5"][0]
    assert s4["x_60_m"] == pytest.approx(s5["x_60_m"], rel=1e-3)
    assert s4["z_60_m"] == pytest.approx(-s5["z_60_m"], rel=2e-3)
    assert s4["pitch_60_deg"] == pytest.approx(-s5["pitch_60_deg"], abs=0.05)


def test_trim_offset_shifts_pitch_by_static_stiffness():
    """delta_x_v = 1e-4 m is *not* negligible for this vehicle: the static pitch stiffness is
    only z_g W ~ 3 N m/rad, so 0.1 mm of CG offset moves the steady pitch by about
    dx W / (z_g W) = 1e-4 / 0.0054 rad ~ 1 deg (reduced by the hull moment in flight)."""
    v = load_vehicle("verification")
    base = ver.summarize(*ver.run_case(ver.CASES["5"], v), "5")
    v = dataclasses.replace(v, mass=dataclasses.replace(v.mass, trim_offset_x_m=1e-4))
    shifted = ver.summarize(*ver.run_case(ver.CASES["5"], v), "5")
    d = shifted["pitch_60_deg"] - base["pitch_60_deg"]
    assert -1.1 < d < -0.3  # forward CG offset: more nose down
