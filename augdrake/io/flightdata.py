"""Reader for glider flight-model input CSVs (a decoded Slocum record on one time base, e.g.
tests/data/flight/comet-2016-174_ctd.csv).

One row per sample, a header of column names (``CSV_HELP`` lists them). A column name may
carry its unit in brackets, ``m_battpos [in]`` or ``sci_water_pressure (dbar)``; without one
the Slocum unit is assumed.
Everything is converted to SI once here (seconds, Pa, rad, m, m^3, kg/m^3) so the models never
see Slocum units. Bad files raise InputError naming the file, line and column.
"""

from __future__ import annotations

import csv
import math
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Optional

import numpy as np

from ..errors import InputError, read_input_text

INCH_M = 0.0254

# quantity -> accepted column names (first present wins) and the default (Slocum) unit.
_COLUMNS = {
    "time": (("time", "m_present_time", "sci_ctd41cp_timestamp"), "s"),
    "pressure": (("sci_water_pressure", "m_pressure", "pressure_bar", "pressure"), "bar"),
    "pitch": (("m_pitch", "pitch"), "rad"),
    "battery": (("m_battpos", "battpos"), "in"),
    "pumped": (("m_ballast_pumped", "m_de_oil_vol", "buoyancy_change_cc"), "cc"),
    "fin": (("m_fin", "fin"), "rad"),
    "heading": (("m_heading", "heading"), "rad"),
    "roll": (("m_roll", "roll"), "rad"),
    "depth": (("m_depth", "depth"), "m"),
    "density": (("rho_insitu", "rho_insitu_constTS", "density"), "kg/m3"),
    "speed_dvl": (("U_dvl",), "m/s"),
}
REQUIRED = ("time", "pressure", "pitch", "pumped")


def _layout() -> str:
    def col(q):
        names, unit = _COLUMNS[q]
        return f"{names[0]} ({unit})"
    return ("CSV, one row per sample, a header of column names: " + ", ".join(
        col(q) for q in REQUIRED) + " required; " + ", ".join(
        col(q) for q in _COLUMNS if q not in REQUIRED) + " optional; other Slocum names and "
        "a unit in brackets are accepted, e.g. 'pitch [deg]'")


# The --help text of the commands that read these files.
CSV_HELP = _layout()

# unit -> factor to SI, per kind of quantity.
_UNITS = {
    "s": {"s": 1.0},
    "bar": {"bar": 1e5, "dbar": 1e4, "pa": 1.0, "kpa": 1e3, "mbar": 100.0},
    "rad": {"rad": 1.0, "deg": math.pi / 180.0},
    "in": {"in": INCH_M, "inch": INCH_M, "m": 1.0, "mm": 1e-3, "cm": 1e-2},
    "cc": {"cc": 1e-6, "cm3": 1e-6, "ml": 1e-6, "m3": 1.0, "l": 1e-3},
    "m": {"m": 1.0},
    "kg/m3": {"kg/m3": 1.0, "kg m-3": 1.0, "kg/m^3": 1.0},
    "m/s": {"m/s": 1.0, "cm/s": 0.01},
}
# What a glider can record, in SI (after unit conversion): a value outside is a unit slip or
# a corrupt cell, and fitting a model to it gives nonsense with no error. Angles beyond these
# in a radians column are nearly always degrees.
_PLAUSIBLE = {
    "pressure": (-2e5, 1.2e8, "gauge pressure of 0-12,000 m"),
    "pitch": (-math.pi / 2, math.pi / 2, "+-90 deg; degrees in a radians column? label it [deg]"),
    "roll": (-math.pi, math.pi, "+-180 deg; degrees in a radians column? label it [deg]"),
    "fin": (-math.pi / 2, math.pi / 2, "+-90 deg; degrees in a radians column? label it [deg]"),
    "heading": (-2 * math.pi, 2 * math.pi, "+-360 deg; degrees in a radians column? label it "
                                           "[deg]"),
    "battery": (-1.0, 1.0, "+-1 m of travel"),
    "pumped": (-0.01, 0.01, "+-10 L of pumped volume"),
    "depth": (-20.0, 12000.0, "0-12,000 m"),
    "density": (900.0, 1100.0, "900-1100 kg/m^3 of sea water"),
    "speed_dvl": (-20.0, 20.0, "+-20 m/s"),
}
_HEADER = re.compile(r"^\s*([^\[\(]+?)\s*(?:[\[\(]\s*([^\]\)]*?)\s*[\]\)])?\s*$")


@dataclass
class FlightData:
    """SI time series on one time base (NaN where a sensor had no value)."""
    path: str
    time: np.ndarray          # s
    pressure: np.ndarray      # Pa (gauge)
    pitch: np.ndarray         # rad, as measured (sensor correction not applied)
    pumped: np.ndarray        # m^3, + buoyant (= -V_b)
    battery: np.ndarray       # m, + forward
    fin: np.ndarray           # rad
    heading: np.ndarray       # rad
    roll: np.ndarray          # rad
    depth: np.ndarray         # m
    density: np.ndarray       # kg/m^3 in situ
    speed_dvl: Optional[np.ndarray]   # m/s or None
    columns: dict             # quantity -> column name used
    notes: list

    def __len__(self):
        return len(self.time)

    def depth_rate_up(self, rho0: Optional[float] = None) -> np.ndarray:
        """Observed vertical velocity (m/s, + up) from the pressure: -dP/dt / (rho g), with
        the in-situ density or a constant rho0 (gliderflight uses a constant)."""
        rho = self.density if rho0 is None else rho0
        return -np.gradient(self.pressure) / np.gradient(self.time) / (rho * 9.81)


def _parse_header(name: str, file: str):
    m = _HEADER.match(name)
    if not m:
        raise InputError(f"cannot parse column header {name!r}", file=file, line=1)
    return m.group(1).strip(), (m.group(2) or "").strip().lower() or None


def read_flight_csv(path: str | Path, *, default_density: float | None = None) -> FlightData:
    path = Path(path)
    f = str(path)
    text = read_input_text(path)
    rows = list(csv.reader(text.splitlines()))
    if not rows or not any(c.strip() for c in rows[0]):
        raise InputError("empty file (expected a header line of column names)", file=f, line=1)
    header = [_parse_header(h, f) for h in rows[0]]
    names = [h[0] for h in header]
    body_lines = [ln for ln, r in enumerate(rows[1:], start=2) if r and any(c.strip() for c in r)]
    body = [rows[ln - 1] for ln in body_lines]
    for ln, r in zip(body_lines, body):
        if len(r) != len(header):
            # A cut-short row would otherwise read as sensors without a value and be filled in.
            raise InputError(f"row has {len(r)} cells, the header {len(header)}", file=f,
                             line=ln)
    if len(body) < 10:
        raise InputError(f"only {len(body)} data rows; a flight record needs many", file=f)

    found, notes, out = {}, [], {}
    for q, (cands, kind) in _COLUMNS.items():
        col = next((c for c in cands if c in names), None)
        if col is None:
            if q in REQUIRED:
                raise InputError(f"missing required column (one of: {', '.join(cands)})",
                                 file=f, line=1, field=q)
            continue
        j = names.index(col)
        unit = header[j][1] or kind
        table = _UNITS[kind]
        if unit not in table:
            raise InputError(f"unknown unit {unit!r} (accepted: {', '.join(table)})",
                             file=f, line=1, field=col)
        vals = np.empty(len(body))
        for i, r in enumerate(body):
            cell = r[j].strip()
            try:
                vals[i] = float(cell) if cell else np.nan
            except ValueError:
                raise InputError(f"not a number: {cell!r}", file=f, line=body_lines[i],
                                 field=col) from None
        si = vals * table[unit]
        lo, hi, what = _PLAUSIBLE.get(q, (-np.inf, np.inf, ""))
        with np.errstate(invalid="ignore"):
            wild = np.flatnonzero(np.isinf(si) | (si < lo) | (si > hi))
        if wild.size:
            i = int(wild[0])
            raise InputError(f"{body[i][j].strip()} [{unit}] is not a plausible {q} ({what})",
                             file=f, line=body_lines[i], field=col)
        if not np.isfinite(vals).any():
            if q in REQUIRED or q == "density":
                raise InputError("column has no finite value (all NaN)", file=f, line=2,
                                 field=col)
            notes.append(f"{col}: all NaN, ignored")
            continue
        found[q] = col
        out[q] = si

    t = out["time"]
    bad_t = np.flatnonzero(~np.isfinite(t))
    if bad_t.size:
        raise InputError("time is NaN", file=f, line=body_lines[int(bad_t[0])],
                         field=found["time"])
    back = np.flatnonzero(np.diff(t) <= 0)
    if back.size:
        i = int(back[0]) + 1
        raise InputError(f"time goes backwards or repeats ({t[i]:.3f} after {t[i - 1]:.3f})",
                         file=f, line=body_lines[i], field=found["time"])

    n = len(t)

    def filled(q, default=None):
        if q not in out:
            if default is None:
                return np.full(n, np.nan)
            return np.full(n, float(default))
        return _interp_gaps(t, out[q])

    if "density" not in out:
        if default_density is None:
            raise InputError("missing in-situ density column (rho_insitu); give "
                             "--density to assume a constant", file=f, line=1, field="density")
        notes.append(f"no density column: constant {default_density} kg/m^3 assumed")
    if "battery" not in out:
        notes.append("no battery-position column: battery fixed at 0")
    if "fin" not in out:
        notes.append("no fin column: fin fixed at 0")
    heading = np.full(n, np.nan)
    if "heading" in out:
        heading, n_bad = repair_heading(t, out["heading"])
        if n_bad:
            notes.append(f"{found['heading']}: {n_bad} rows interpolated the long way across "
                         "north (0/2 pi) when the file was made; re-interpolated the short way")
    return FlightData(
        path=f, time=t, pressure=filled("pressure"), pitch=filled("pitch"),
        pumped=filled("pumped"), battery=filled("battery", 0.0), fin=filled("fin", 0.0),
        heading=heading, roll=filled("roll", 0.0),
        depth=filled("depth") if "depth" in out else filled("pressure") / (1025 * 9.81),
        density=filled("density", default_density),
        speed_dvl=out.get("speed_dvl"), columns=found, notes=notes)


# A heading step faster than this (rad/s, 11.5 deg/s) between two rows is suspect: the
# fastest real turns in the developers' four records are ~0.18 rad/s over one 1 s row.
_SWEEP_RATE = 0.2
# The two engineering records either side of north lie within this of it (rad): 4 s of the
# fastest turn; a sweep's interpolated rows lie farther away.
_NEAR_NORTH = 0.5


def repair_heading(t, h):
    """Heading with the rows that were interpolated the long way across north removed and
    refilled the short way. The developers' CSVs put the engineering heading (~4 s records)
    on the CTD time base by plain linear interpolation, so between records at 6.2 and 0.1 rad
    the rows sweep through south at ~1.5 rad/s and a turning record loses its turns when
    unwrapped. Signature: a run of fast steps of one sign (real wraps are single steps of
    nearly 2 pi) whose raw values span more than pi; its rows away from north are dropped
    and refilled from the unwrapped rest. Returns (heading in [0, 2 pi) with gaps filled,
    rows replaced)."""
    h = np.asarray(h, dtype=float)
    ok = np.flatnonzero(np.isfinite(h))
    if ok.size < 3:
        return _interp_gaps(t, h) if ok.size else h.copy(), 0
    hv, tv = h[ok], t[ok]
    d = np.diff(hv)
    # A real wrap is one step between two rows near north, 2 pi - 2 _NEAR_NORTH or more.
    fast = (np.abs(d) / np.diff(tv) > _SWEEP_RATE) & (np.abs(d) < 2 * (math.pi - _NEAR_NORTH))
    bad = np.zeros(hv.size, dtype=bool)
    i = 0
    while i < d.size:
        if not fast[i]:
            i += 1
            continue
        j = i
        while j + 1 < d.size and fast[j + 1] and np.sign(d[j + 1]) == np.sign(d[i]):
            j += 1
        a, b = i, j + 1                  # the run's first and last rows
        if abs(hv[b] - hv[a]) > math.pi:
            run = np.arange(a, b + 1)
            north = np.minimum(np.mod(hv[run], 2 * math.pi),
                               2 * math.pi - np.mod(hv[run], 2 * math.pi))
            bad[run[1:-1]] = True
            bad[run[north > _NEAR_NORTH]] = True
        i = j + 1
    # Gaps (and the dropped rows) filled like the other columns, on the unwrapped angle.
    keep = ~bad
    out = np.mod(np.interp(t, tv[keep], np.unwrap(hv[keep])), 2 * math.pi)
    return out, int(bad.sum())


def _interp_gaps(t, x):
    """Linear interpolation over interior NaN gaps, edge values held (Slocum logs a sensor
    only when it changes); never extrapolates beyond the nearest real value."""
    ok = np.isfinite(x)
    if ok.all():
        return x.copy()
    return np.interp(t, t[ok], x[ok])
