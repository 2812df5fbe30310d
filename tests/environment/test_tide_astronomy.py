"""Tidal astronomy (V, f, u) against XTide's tables and utide's independent implementation."""
import numpy as np
import pytest

from augdrake.config import load_yaml
from augdrake.environment import tidal as T

SPEC_CONSTITUENTS = ["M2", "S2", "N2", "K2", "K1", "O1", "P1", "Q1", "M4"]


@pytest.fixture(scope="module")
def tables(test_data):
    return load_yaml(test_data / "tidal" / "harmonic_current_stations.yaml")[
        "astronomical_arguments"]


def _wrap(x):
    return (x + 180.0) % 360.0 - 180.0


def test_yearly_arguments_match_xtide_tables(tables):
    """V0+u at 1 January and mid-year f for every constituent the stations use, 2014-2030."""
    years = tables["years"]
    assert len(tables["constituents"]) == 32
    for name, tab in tables["constituents"].items():
        for j, year in enumerate(years):
            v0u, f = T.yearly_v0u_f(name, year)
            assert abs(_wrap(v0u - tab["v0u_deg"][j])) < 0.5, (name, year, v0u)
            assert abs(f - tab["f"][j]) < 0.01, (name, year, f)


def test_speeds_follow_from_doodson_coefficients(tables):
    for name, tab in tables["constituents"].items():
        assert T.constituent_speed(name) == pytest.approx(tab["speed_deg_per_hour"], abs=1e-6)


@pytest.mark.parametrize("when", ["2000-07-01T00:00:00Z", "2021-07-01T06:00:00Z",
                                  "2030-07-01T12:00:00Z"])
def test_nodal_terms_agree_with_utide(when):
    from utide._ut_constants import constit_index_dict
    from utide.harmonics import FUV
    t = T.parse_utc(when)
    datenum = t / 86400.0 + 719163.0  # utide's python-epoch datenum
    a = T.astronomical_arguments(t)
    for name in SPEC_CONSTITUENTS:
        F, U, V = FUV(np.array([datenum]), datenum, np.array([constit_index_dict[name]]), 45.0,
                      [0, 0, 0, 0])
        f, u = T.nodal_fu(name, a)
        phase = T.equilibrium_V(name, a) + u
        # spec 4.5: 0.5 deg in V+u (Q1 1.5); P1 has no Schureman correction but utide adds
        # satellites worth ~0.65 deg; Q1's f takes O1's factor (satellites differ by ~0.02)
        tol_v = {"Q1": 1.5, "P1": 0.75}.get(name, 0.5)
        tol_f = {"Q1": 0.025}.get(name, 0.01)
        assert abs(_wrap(phase - (U[0, 0] + V[0, 0]) * 360.0)) < tol_v, name
        assert abs(f - F[0, 0]) < tol_f, name


def test_s2_and_m2_reference_values():
    # At 2000-01-01 00:00 UTC, tau0 = 180: V(S2) = 360 = 0; M2's V = 2*180 - 2s + 2h
    a = T.astronomical_arguments(T.parse_utc("2000-01-01T00:00:00Z"))
    assert T.equilibrium_V("S2", a) % 360.0 == pytest.approx(0.0, abs=1e-9)
    s, h = 218.3164 - 481267.8812 * 0.5 / 36525, 280.4661 - 36000.7698 * 0.5 / 36525
    assert T.equilibrium_V("M2", a) == pytest.approx(360 - 2 * s + 2 * h, abs=1e-6)
