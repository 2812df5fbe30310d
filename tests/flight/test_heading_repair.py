"""The flight-CSV reader undoes the long-way interpolation of the heading across north."""

import math

import numpy as np
import pandas as pd
import pytest

from augdrake.io.flightdata import read_flight_csv, repair_heading


def _turn(rate=0.05, t_end=600.0):
    """A glider turning steadily through north several times: the true heading at 1 Hz and
    the file's version, the 4 s engineering records interpolated linearly in raw radians."""
    t = np.arange(0.0, t_end, 1.0)
    true = np.mod(6.0 + rate * t, 2 * math.pi)
    te = np.arange(0.0, t_end, 4.0) + 0.5
    return t, true, np.interp(t, te, np.mod(6.0 + rate * te, 2 * math.pi))


def test_long_way_rows_replaced_short_way():
    t, true, filed = _turn()
    err_filed = np.abs(np.remainder(filed - true + math.pi, 2 * math.pi) - math.pi)
    assert err_filed.max() > 2.0                       # the file sweeps through south
    rep, n = repair_heading(t, filed)
    err = np.abs(np.remainder(rep - true + math.pi, 2 * math.pi) - math.pi)
    inside = (t > 0.5) & (t < 596.5)                   # the file holds its edge records
    assert n >= 8 and err[inside].max() < 0.01
    turned = np.unwrap(rep)[-1] - np.unwrap(rep)[0]
    assert turned == pytest.approx(0.05 * 596.0, abs=0.01)


def test_a_clean_record_is_left_alone():
    t, true, _ = _turn(rate=-0.12)                     # real wraps, no interpolation
    rep, n = repair_heading(t, true)
    assert n == 0 and np.allclose(rep, true, atol=1e-12, rtol=0)


def test_sebastian_turns_restored(shared_data):
    """sebastian-2014-204 hovers around north: the file's unwrapped heading turns 1,094 deg,
    the engineering records 13 deg."""
    d = read_flight_csv(shared_data / "flight" / "sebastian-2014-204_ctd.csv")
    e = pd.read_csv(shared_data / "flight" / "sebastian-2014-204_eng.csv",
                    usecols=["time", "m_heading"]).dropna()
    truth = np.interp(d.time, e.time, np.unwrap(e.m_heading.to_numpy()))
    inside = (d.time > e.time.iloc[0]) & (d.time < e.time.iloc[-1])
    err = np.degrees(np.remainder(d.heading - truth + math.pi, 2 * math.pi) - math.pi)[inside]
    assert np.sqrt(np.mean(err ** 2)) < 2.0            # 10.4 deg as filed
    psi = np.unwrap(d.heading)
    assert abs(math.degrees(psi[-1] - psi[0]) - 13.0) < 5.0
    assert any("across north" in n for n in d.notes)
