"""Tidal currents: NOAA max/slack event tables and harmonic constituents (spec environment §4).

Both sources give the signed speed along the station's flood/ebb axis (m/s, + = flood) as a
function of absolute UTC time in Unix seconds; :class:`TidalCurrent` (in ``currents.py``) turns
it into a NED vector with separate flood and ebb directions.

Astronomy (equilibrium arguments V, nodal factors f and phase corrections u) is implemented here
from Schureman's formulas (Manual of Harmonic Analysis and Prediction of Tides, 1958) on the
mean longitudes of spec §4.5, in the way XTide uses them: V0 at 00:00 UTC on 1 January, f and u
at the middle of the year, held for the whole calendar year. No maintained Python library
exposes that per-constituent astronomy for current stations (utide's internals are private and
use satellite-sum nodal corrections, pytides is unmaintained), so the tests cross-check this
implementation against utide's ``FUV`` and against the per-year tables stored with the XTide
constants (``astronomical_arguments`` in harmonic_current_stations.yaml), which can also be used
directly (``nodal: file``).
"""

from __future__ import annotations

import csv
import math
import warnings
from bisect import bisect_right
from dataclasses import dataclass
from datetime import datetime, timezone
from pathlib import Path

import numpy as np

from ..config import load_yaml
from ..errors import InputError, read_input_text

KNOT = 0.514444  # m/s per knot (spec §1)
_D2R = math.pi / 180.0

# --------------------------------------------------------------------------------------------
# time helpers


def parse_utc(value) -> float:
    """ISO 8601 string / datetime / Unix seconds -> Unix seconds (UTC).

    Naive strings are rejected unless they end in Z or carry an offset: tide times are UTC and a
    silently local time would shift the tide by hours (spec §1)."""
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        return float(value)
    if isinstance(value, datetime):
        dt = value
    elif isinstance(value, str):
        s = value.strip()
        if s.endswith("Z") or s.endswith("z"):
            s = s[:-1] + "+00:00"
        try:
            dt = datetime.fromisoformat(s)
        except ValueError:
            raise InputError(f"not an ISO 8601 time: {value!r}") from None
    else:
        raise InputError(f"not a time: {value!r}")
    if dt.tzinfo is None:
        raise InputError(f"time {value!r} has no UTC designator (append Z or +00:00)")
    return dt.timestamp()


def iso_utc(unix_s: float) -> str:
    return datetime.fromtimestamp(unix_s, timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ")


def _year_start(year: int) -> float:
    return datetime(year, 1, 1, tzinfo=timezone.utc).timestamp()


def _year_of(unix_s: float) -> int:
    return datetime.fromtimestamp(unix_s, timezone.utc).year


# --------------------------------------------------------------------------------------------
# astronomy


def astronomical_arguments(unix_s: float) -> dict:
    """Mean longitudes (deg) of spec §4.5 and Schureman's I, nu, xi, nu', nu'' (deg)."""
    T = (unix_s - 946728000.0) / (86400.0 * 36525.0)  # Julian centuries from J2000.0 12:00 UTC
    hours = (unix_s / 3600.0) % 24.0
    s = 218.3164 + 481267.8812 * T
    h = 280.4661 + 36000.7698 * T
    p = 83.3535 + 4069.0137 * T
    N = 125.0445 - 1934.1363 * T
    p1 = 282.9373 + 1.7195 * T  # solar perigee, needed by T2/R2
    tau0 = 180.0 + 15.0 * hours
    # Schureman §§ 61-64: obliquity of the lunar orbit to the equator and the node terms.
    w, i, n = 23.452 * _D2R, 5.145 * _D2R, N * _D2R
    cosI = math.cos(i) * math.cos(w) - math.sin(i) * math.sin(w) * math.cos(n)
    I = math.acos(cosI)
    nu = math.asin(math.sin(i) * math.sin(n) / math.sin(I))
    t1 = math.cos(0.5 * (w - i)) / math.cos(0.5 * (w + i)) * math.tan(0.5 * n)
    t2 = math.sin(0.5 * (w - i)) / math.sin(0.5 * (w + i)) * math.tan(0.5 * n)
    a1, a2 = math.atan(t1), math.atan(t2)
    # atan branch must follow N/2 through +-90 deg
    a1 += math.pi * round((0.5 * n - a1) / math.pi)
    a2 += math.pi * round((0.5 * n - a2) / math.pi)
    xi = -((a1 - 0.5 * n) + (a2 - 0.5 * n))  # Schureman eq. 214
    nup = math.atan2(math.sin(2 * I) * math.sin(nu), math.sin(2 * I) * math.cos(nu) + 0.3347)
    nupp = 0.5 * math.atan2(math.sin(I) ** 2 * math.sin(2 * nu),
                            math.sin(I) ** 2 * math.cos(2 * nu) + 0.0727)
    P = p * _D2R - xi
    return dict(T=tau0, s=s, h=h, p=p, N=N, p1=p1, I=I, nu=nu, xi=xi, nup=nup, nupp=nupp, P=P)


def _fu_base(kind: str, a: dict) -> tuple[float, float]:
    """Schureman node factor f and correction u (rad) of a basic constituent type."""
    I, nu, xi, nup, nupp, P = a["I"], a["nu"], a["xi"], a["nup"], a["nupp"], a["P"]
    if kind == "none":
        return 1.0, 0.0
    if kind == "M2":
        return math.cos(I / 2) ** 4 / 0.9154, 2 * xi - 2 * nu
    if kind == "O1":
        return math.sin(I) * math.cos(I / 2) ** 2 / 0.3800, 2 * xi - nu
    if kind == "K1":
        f = math.sqrt(0.8965 * math.sin(2 * I) ** 2 + 0.6001 * math.sin(2 * I) * math.cos(nu)
                      + 0.1006)
        return f, -nup
    if kind == "K2":
        f = math.sqrt(19.0444 * math.sin(I) ** 4 + 2.7702 * math.sin(I) ** 2 * math.cos(2 * nu)
                      + 0.0981)
        return f, -2 * nupp
    if kind == "J1":
        return math.sin(2 * I) / 0.7214, -nu
    if kind == "OO1":
        return math.sin(I) * math.sin(I / 2) ** 2 / 0.01640, -2 * xi - nu
    if kind == "M3":
        return math.cos(I / 2) ** 6 / 0.8758, 3 * xi - 3 * nu
    if kind == "L2":
        fm2, um2 = _fu_base("M2", a)
        tan2 = math.tan(I / 2) ** 2
        ra_inv = math.sqrt(1 - 12 * tan2 * math.cos(2 * P) + 36 * tan2 ** 2)
        R = math.atan2(math.sin(2 * P), 1 / (6 * tan2) - math.cos(2 * P))
        return fm2 * ra_inv, um2 - R
    if kind == "M1":
        # Schureman eqs. 197, 203 as XTide applies them: O1-type factor times 1/Qa, and the
        # perigee term Q carried in u (V of M1 then has no p, although its speed does).
        fo1, _ = _fu_base("O1", a)
        qa_inv = math.sqrt(2.310 + 1.435 * math.cos(2 * P))
        Q = math.atan2((5 * math.cos(I) - 1) * math.sin(P), (7 * math.cos(I) + 1) * math.cos(P))
        return fo1 * qa_inv, xi - nu + Q
    raise KeyError(kind)


# name -> (T, s, h, p, p1, offset_deg, nodal type); V = T*tau0 + s*s + h*h + p*p + p1*p1 + off.
_BASIC = {
    "SA": (0, 0, 1, 0, 0, 0, "none"),
    "SSA": (0, 0, 2, 0, 0, 0, "none"),
    "2Q1": (1, -4, 1, 2, 0, 90, "O1"),
    "Q1": (1, -3, 1, 1, 0, 90, "O1"),
    "RHO1": (1, -3, 3, -1, 0, 90, "O1"),
    "O1": (1, -2, 1, 0, 0, 90, "O1"),
    "M1": (1, -1, 1, 0, 0, -90, "M1"),  # p enters through Q in u, see _fu_base
    "P1": (1, 0, -1, 0, 0, 90, "none"),
    "K1": (1, 0, 1, 0, 0, -90, "K1"),
    "J1": (1, 1, 1, -1, 0, -90, "J1"),
    "OO1": (1, 2, 1, 0, 0, -90, "OO1"),
    "2N2": (2, -4, 2, 2, 0, 0, "M2"),
    "MU2": (2, -4, 4, 0, 0, 0, "M2"),
    "N2": (2, -3, 2, 1, 0, 0, "M2"),
    "NU2": (2, -3, 4, -1, 0, 0, "M2"),
    "M2": (2, -2, 2, 0, 0, 0, "M2"),
    "LDA2": (2, -1, 0, 1, 0, 180, "M2"),
    "L2": (2, -1, 2, -1, 0, 180, "L2"),
    "T2": (2, 0, -1, 0, 1, 0, "none"),
    "S2": (2, 0, 0, 0, 0, 0, "none"),
    "K2": (2, 0, 2, 0, 0, 0, "K2"),
    "M3": (3, -3, 3, 0, 0, 0, "M3"),
}
# shallow-water and compound constituents as integer combinations of basic ones
_COMPOUND = {
    "MK3": {"M2": 1, "K1": 1},
    "2MK3": {"M2": 2, "K1": -1},
    "M4": {"M2": 2},
    "MN4": {"M2": 1, "N2": 1},
    "MS4": {"M2": 1, "S2": 1},
    "S4": {"S2": 2},
    "M6": {"M2": 3},
    "S6": {"S2": 3},
    "M8": {"M2": 4},
    "2SM2": {"S2": 2, "M2": -1},
}
_RATES = (15.0, 481267.8812 / 876600.0, 36000.7698 / 876600.0, 4069.0137 / 876600.0,
          1.7195 / 876600.0)  # deg per mean solar hour of tau0, s, h, p, p1

KNOWN_CONSTITUENTS = tuple(sorted(set(_BASIC) | set(_COMPOUND)))


def constituent_speed(name: str) -> float:
    """Angular speed (deg/h) from the Doodson-type coefficients."""
    if name == "M1":  # NOS M1 runs at T - s + h + p (the p of its V sits in Q)
        return _RATES[0] - _RATES[1] + _RATES[2] + _RATES[3]
    if name in _BASIC:
        c = _BASIC[name]
        return sum(k * r for k, r in zip(c[:5], _RATES))
    return sum(n * constituent_speed(b) for b, n in _COMPOUND[name].items())


def equilibrium_V(name: str, a: dict) -> float:
    """Equilibrium argument V (deg, unwrapped) at the time the arguments ``a`` were taken."""
    if name in _BASIC:
        c = _BASIC[name]
        return c[0] * a["T"] + c[1] * a["s"] + c[2] * a["h"] + c[3] * a["p"] + c[4] * a["p1"] + c[5]
    return sum(n * equilibrium_V(b, a) for b, n in _COMPOUND[name].items())


def nodal_fu(name: str, a: dict) -> tuple[float, float]:
    """(f, u in deg) for one constituent."""
    if name in _BASIC:
        f, u = _fu_base(_BASIC[name][6], a)
        return f, u / _D2R
    f, u = 1.0, 0.0
    for b, n in _COMPOUND[name].items():
        fb, ub = nodal_fu(b, a)
        f *= fb ** abs(n)
        u += n * ub
    return f, u


def yearly_v0u_f(name: str, year: int) -> tuple[float, float]:
    """XTide convention: V0 at 00:00 UTC 1 January plus u, and f, both nodal terms at mid-year."""
    a0 = astronomical_arguments(_year_start(year))
    mid = 0.5 * (_year_start(year) + _year_start(year + 1))
    f, u = nodal_fu(name, astronomical_arguments(mid))
    return (equilibrium_V(name, a0) + u) % 360.0, f


# --------------------------------------------------------------------------------------------
# harmonic stations


@dataclass
class Constituent:
    name: str
    amplitude: float       # in station units (knots or knots^2)
    phase_gmt_deg: float   # Greenwich phase lag G (kappa)
    speed_deg_h: float


class HarmonicStation:
    """A reference current station: u(t) = Z0 + sum f A cos(V + u - G) (spec §4.5).

    ``nodal='computed'`` uses the astronomy above (any year); ``nodal='file'`` uses the per-year
    V0+u / f tables shipped with the constants (the XTide numbers) and refuses other years;
    ``nodal='auto'`` uses the tables where they cover the year and the astronomy elsewhere
    (the two agree within 0.4 deg and 0.0002 in f for 2014-2030).
    Predictions are in m/s along the flood axis; ``knots^2`` stations return the signed square
    root of the harmonic sum (hydraulic currents)."""

    def __init__(self, *, id: str, name: str, constituents: list[Constituent], mean: float,
                 units: str, flood_deg: float | None, ebb_deg: float | None,
                 latitude: float, longitude: float, depth_m: float | None,
                 nodal: str = "computed", file_tables: dict | None = None,
                 source: str | None = None):
        self.id, self.name, self.constituents = id, name, constituents
        self.mean, self.units = mean, units
        self.flood_deg, self.ebb_deg = flood_deg, ebb_deg
        self.latitude, self.longitude, self.depth_m = latitude, longitude, depth_m
        self.nodal, self.file_tables, self.source = nodal, file_tables, source
        self._squared = units == "knots^2"
        self._scale = KNOT
        self._year = None
        self._omega = np.array([c.speed_deg_h * _D2R / 3600.0 for c in constituents])  # rad/s
        self._amp = np.zeros(len(constituents))
        self._phase = np.zeros(len(constituents))
        self._y0 = self._y1 = 0.0
        self._years: dict = {}

    def _table_only(self) -> list[str]:
        return [c.name for c in self.constituents if c.name not in KNOWN_CONSTITUENTS]

    def time_span_unix(self):
        """The years this station answers for: any with computed astronomy; with nodal: file,
        or auto and a constituent only the file's tables have, the tables' years."""
        if not self.file_tables or not (self.nodal == "file" or
                                        (self.nodal == "auto" and self._table_only())):
            return None
        years = self.file_tables["years"]
        return _year_start(years[0]), _year_start(years[-1] + 1)

    @property
    def span_hint(self) -> str:
        only = self._table_only()
        if only:
            return (f"or extend the file's astronomical_arguments ({', '.join(only)} have no "
                    "computed astronomy)")
        return "or give the layer nodal: computed"

    def _coeffs(self, year: int):
        """(f*A, phase at t=0) per constituent for one calendar year, cached."""
        got = self._years.get(year)
        if got is not None:
            return got
        t0 = _year_start(year)
        amp = np.zeros(len(self.constituents))
        phase = np.zeros(len(self.constituents))
        for k, c in enumerate(self.constituents):
            use_file = self.nodal == "file" or (
                self.nodal == "auto" and self.file_tables is not None
                and year in self.file_tables["years"]
                and c.name in self.file_tables["constituents"])
            if use_file:
                tab = self.file_tables["constituents"][c.name]
                years = self.file_tables["years"]
                if year not in years:
                    raise InputError(f"year {year} outside the astronomical_arguments table "
                                     f"({years[0]}..{years[-1]}); use nodal: computed",
                                     file=self.source, field="astronomical_arguments")
                j = years.index(year)
                v0u, f = tab["v0u_deg"][j], tab["f"][j]
            elif c.name in KNOWN_CONSTITUENTS:
                v0u, f = yearly_v0u_f(c.name, year)
            else:
                years = self.file_tables["years"] if self.file_tables else []
                span = f"{years[0]}..{years[-1]}" if years else "no year"
                raise InputError(f"constituent {c.name} has no computed astronomy, and the "
                                 f"file's astronomical_arguments cover {span}, not {year}",
                                 file=self.source, field="astronomical_arguments")
            amp[k] = f * c.amplitude
            # V0+u holds at t0 of the year; omega * (t - t0) is added at evaluation
            phase[k] = (v0u - c.phase_gmt_deg) * _D2R - self._omega[k] * t0
        if len(self._years) > 8:
            self._years.clear()
        self._years[year] = (amp, phase)
        return amp, phase

    def _sum(self, year, unix_s):
        amp, phase = self._coeffs(year)
        return float(np.dot(amp, np.cos(self._omega * unix_s + phase)))

    def harmonic_sum(self, unix_s: float) -> float:
        """Z-free constituent sum S(t) in station units.

        f and V0+u change at each new year; the two years' sums are blended over +-1 h around
        1 January 00:00 with a C2 smoothstep weight (XTide blends with such a polynomial), so
        the current and its first two derivatives are continuous there (a linear blend leaves
        kinks in the slope)."""
        if not (self._y0 <= unix_s < self._y1):
            self._year = _year_of(unix_s)
            self._y0, self._y1 = _year_start(self._year), _year_start(self._year + 1)
            self._amp, self._phase = self._coeffs(self._year)
        s = float(np.dot(self._amp, np.cos(self._omega * unix_s + self._phase)))
        if unix_s - self._y0 < 3600.0 or self._y1 - unix_s < 3600.0:
            near_start = unix_s - self._y0 < 3600.0
            edge = self._y0 if near_start else self._y1
            other = self._year - 1 if near_start else self._year + 1
            x = (unix_s - edge) / 3600.0           # -1 .. 1 across the new year
            w_new = 0.5 + x * (15.0 - x * x * (10.0 - 3.0 * x * x)) / 16.0
            w = w_new if near_start else 1.0 - w_new  # weight of this year's sum
            try:
                s = w * s + (1.0 - w) * self._sum(other, unix_s)
            except InputError:
                pass  # neighbouring year outside a nodal: file table: no blend
        return s

    def speed_major(self, unix_s: float) -> float:
        """Signed speed along the flood axis, m/s (+ = flood)."""
        s = self.harmonic_sum(unix_s)
        if self._squared:
            s = math.copysign(math.sqrt(abs(s)), s)
        return (self.mean + s) * self._scale

    def series(self, unix_s: np.ndarray) -> np.ndarray:
        return np.array([self.speed_major(float(t)) for t in np.asarray(unix_s, float)])


def _finite_number(value, file, line, field) -> None:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise InputError(f"expected a finite number, got {value!r}", file=file, line=line,
                         field=field)


def _check_tables(tables, f) -> None:
    """astronomical_arguments: a years list and, per constituent, one V0+u and one f per year."""
    line = getattr(tables, "line", None)
    years = tables.get("years") if isinstance(tables, dict) else None
    cons = tables.get("constituents") if isinstance(tables, dict) else None
    if not isinstance(years, list) or not years or not isinstance(cons, dict):
        raise InputError("needs years: [...] and constituents: {name: {v0u_deg, f}}", file=f,
                         line=line, field="astronomical_arguments")
    for name, tab in cons.items():
        where = f"astronomical_arguments.constituents.{name}"
        ln = getattr(cons, "key_lines", {}).get(name, line)
        for key in ("v0u_deg", "f"):
            vals = tab.get(key) if isinstance(tab, dict) else None
            if not isinstance(vals, list) or len(vals) != len(years):
                raise InputError(f"{key} must list one value per year ({len(years)})", file=f,
                                 line=ln, field=f"{where}.{key}")
            for v in vals:
                _finite_number(v, f, ln, f"{where}.{key}")


def load_harmonic_stations(path: str | Path, *, nodal: str = "computed",
                           only=None) -> dict[str, HarmonicStation]:
    """Read harmonic_current_stations.yaml-style files strictly (unknown constituents,
    inconsistent speeds, bad units -> InputError with file and line).

    ``nodal='auto'`` accepts a constituent the astronomy knows or the file's own
    astronomical_arguments tables cover. ``only``: the station ids wanted; the others are not
    validated, so one bad station does not block the rest of the file."""
    path = Path(path)
    data = load_yaml(path)
    f = str(path)
    if not isinstance(data, dict) or "reference_stations" not in data:
        raise InputError("missing required key", file=f, field="reference_stations")
    tables = data.get("astronomical_arguments")
    if nodal == "file" and tables is None:
        raise InputError("nodal: file needs an astronomical_arguments section", file=f)
    if tables is not None:
        _check_tables(tables, f)
    out = {}
    for k, st in enumerate(data["reference_stations"]):
        line = getattr(st, "line", None)
        where = f"reference_stations[{k}]"
        if only is not None and isinstance(st, dict) and st.get("id") not in only:
            continue
        try:
            sid = st["id"]
            units = st["units"]
            cons_raw = st["constituents"]
        except (KeyError, TypeError) as e:
            raise InputError(f"missing required key {e}", file=f, line=line, field=where) from None
        if units not in ("knots", "knots^2"):
            raise InputError(f"unknown units {units!r} (knots or knots^2)", file=f, line=line,
                             field=f"{where}.units")
        cons = []
        lines = getattr(cons_raw, "item_lines", [line] * len(cons_raw))
        for row, ln in zip(cons_raw, lines):
            if not (isinstance(row, list) and len(row) == 5):
                raise InputError("constituent row must be [name, amplitude, kappa_prime, "
                                 "greenwich_phase, speed]", file=f, line=ln, field=where)
            name, amp, _kp, g, speed = row
            for value, what in ((amp, "amplitude"), (_kp, "kappa_prime"),
                                (g, "greenwich_phase"), (speed, "speed")):
                _finite_number(value, f, ln, f"{where}.{name}.{what}")
            top = MAX_TIDAL_SPEED_MPS / KNOT * (MAX_TIDAL_SPEED_MPS / KNOT
                                                if units == "knots^2" else 1.0)
            if abs(amp) > top:
                # a unit slip, and predictions of 300-digit speeds
                raise InputError(f"amplitude {amp:g} {units} is not a tidal current (at most "
                                 f"{top:.0f} {units})", file=f, line=ln,
                                 field=f"{where}.{name}.amplitude")
            known_file = tables is not None and name in tables.get("constituents", {})
            if nodal == "auto" and name not in KNOWN_CONSTITUENTS and not known_file:
                raise InputError(f"unknown constituent {name!r}: neither the astronomy (known: "
                                 f"{', '.join(KNOWN_CONSTITUENTS)}) nor the file's "
                                 "astronomical_arguments have it", file=f, line=ln, field=where)
            if nodal == "computed" and name not in KNOWN_CONSTITUENTS:
                raise InputError(f"unknown constituent {name!r} (known: "
                                 f"{', '.join(KNOWN_CONSTITUENTS)})", file=f, line=ln, field=where)
            if nodal == "file" and not known_file:
                raise InputError(f"constituent {name!r} has no astronomical_arguments entry",
                                 file=f, line=ln, field=where)
            if name in KNOWN_CONSTITUENTS and abs(constituent_speed(name) - speed) > 1e-4:
                raise InputError(f"constituent {name} speed {speed} deg/h disagrees with "
                                 f"{constituent_speed(name):.7f}", file=f, line=ln, field=where)
            cons.append(Constituent(name, float(amp), float(g), float(speed)))
        for key in ("mean_current", "latitude", "longitude", "flood_direction_deg_true",
                    "ebb_direction_deg_true", "depth_m"):
            if st.get(key) is not None:
                _finite_number(st[key], f, st.key_lines.get(key, line)
                               if hasattr(st, "key_lines") else line, f"{where}.{key}")
        out[sid] = HarmonicStation(
            id=sid, name=st.get("name", sid), constituents=cons,
            mean=float(st.get("mean_current", 0.0) or 0.0), units=units,
            flood_deg=st.get("flood_direction_deg_true"), ebb_deg=st.get("ebb_direction_deg_true"),
            latitude=float(st["latitude"]), longitude=float(st["longitude"]),
            depth_m=st.get("depth_m"), nodal=nodal, file_tables=tables, source=f)
    return out


# --------------------------------------------------------------------------------------------
# event tables


_T_FIELDS = ("date_time (gmt)", "time_utc", "time", "date_time")
_KIND_FIELDS = ("event", "kind", "type")
# informational columns of CO-OPS exports and of the normalised table (directions come from
# the layer config)
_EXTRA_FIELDS = {"flood_toward_deg", "ebb_toward_deg", "bin_depth_m", "meanflooddir",
                 "meanebbdir", "bin", "depth"}
_SPEED_FIELDS = {"speed (cm/sec)": 0.01, "speed (knots)": KNOT, "velocity_major_mps": 1.0,
                 "velocity_major (cm/sec)": 0.01, "velocity_major (knots)": KNOT}


# The fastest tidal currents known (Saltstraumen, Moskstraumen) reach ~10 m/s; a faster event
# is a unit slip (cm/s read as m/s) or a corrupt row, and would make the run crawl.
MAX_TIDAL_SPEED_MPS = 12.0
# A CO-OPS table lists a slack or a maximum every 3 h or so (ACT1951 2020-22: at most 6.75 h
# apart); between events farther apart than this the table has a hole, not a tide to
# interpolate.
MAX_EVENT_GAP_S = 24 * 3600.0


@dataclass
class TideEvent:
    t: float       # unix s
    kind: str      # slack | flood | ebb
    v: float       # signed m/s (0 at slack)
    line: int


def _gmt_minutes(ts: str) -> float:
    """Unix time of 'YYYY-MM-DD HH:MM' (GMT). The zero-padded form NOAA writes is read by
    slicing (strptime was 0.10 of the 0.17 s to read a three-year table), anything else by
    strptime, which accepts the same strings; ValueError if bad."""
    digits = ts[:4] + ts[5:7] + ts[8:10] + ts[11:13] + ts[14:]
    if len(ts) == 16 and ts[4] == ts[7] == "-" and ts[10] == " " and ts[13] == ":" and \
            digits.isascii() and digits.isdigit():
        return datetime(int(ts[:4]), int(ts[5:7]), int(ts[8:10]), int(ts[11:13]), int(ts[14:]),
                        tzinfo=timezone.utc).timestamp()
    return datetime.strptime(ts, "%Y-%m-%d %H:%M").replace(tzinfo=timezone.utc).timestamp()


def read_event_table(path: str | Path) -> list[TideEvent]:
    """NOAA CO-OPS annual max/slack table or augdrake's normalised event table (spec §4.2-4.3).

    Times must be GMT/UTC; the sign comes from Event and is checked against the speed."""
    path = Path(path)
    f = str(path)
    text = read_input_text(path)
    # The same table is read again at the end of a run (the track plot's current arrows): the
    # parse (~50 ms for a year of a CO-OPS table) is kept per file and text, and its warning
    # given again, so a second read is the first one's result at the cost of reading the file.
    done = _EVENT_TABLES.get((f, text))
    if done is not None:
        events, disagree = done
    else:
        events, disagree = _parse_event_table(f, text)
        if len(_EVENT_TABLES) >= 4:
            _EVENT_TABLES.pop(next(iter(_EVENT_TABLES)))
        _EVENT_TABLES[(f, text)] = events, disagree
    if disagree:
        warnings.warn(f"{f}: {len(disagree)} event speeds disagree in sign with their Event "
                      f"(first at line {disagree[0]}); sign taken from Event", stacklevel=2)
    return list(events)


_EVENT_TABLES: dict = {}


def _parse_event_table(f: str, text: str) -> tuple[list[TideEvent], list[int]]:
    rows = csv.reader(text.splitlines())
    header = None
    events: list[TideEvent] = []
    disagree = []
    for ln, row in enumerate(rows, start=1):
        cells = [c.strip() for c in row]
        if not any(cells) or cells[0].startswith("#"):
            continue
        if header is None:
            header = [c.lower() for c in cells]
            it = next((header.index(n) for n in _T_FIELDS if n in header), None)
            ik = next((header.index(n) for n in _KIND_FIELDS if n in header), None)
            isp = next((header.index(n) for n in _SPEED_FIELDS if n in header), None)
            if "date_time (lst)" in header or "date_time (lst/ldt)" in header:
                raise InputError("local-time tables are not accepted; download in GMT", file=f,
                                 line=ln)
            known = set(_T_FIELDS) | set(_KIND_FIELDS) | set(_SPEED_FIELDS) | _EXTRA_FIELDS
            unknown = [c for c in header if c not in known]
            if unknown:
                raise InputError(f"unknown column(s) {', '.join(map(repr, unknown))} (a speed "
                                 "column must name its units, e.g. 'Speed (cm/sec)')", file=f,
                                 line=ln)
            missing = [w for w, i in (("time", it), ("event", ik), ("speed", isp)) if i is None]
            if missing:
                raise InputError(f"header lacks column(s) {', '.join(missing)}; expected "
                                 "'Date_Time (GMT), Event, Speed (cm/sec)' or 'time_utc,kind,"
                                 "velocity_major_mps'", file=f, line=ln)
            scale = _SPEED_FIELDS[header[isp]]
            continue
        if len(cells) <= max(it, ik, isp):
            raise InputError(f"expected {len(header)} columns, got {len(cells)}", file=f, line=ln)
        ts = cells[it]
        try:
            if "T" in ts or ts.endswith("Z"):
                t = parse_utc(ts if (ts.endswith("Z") or "+" in ts[10:]) else ts + "Z")
            else:
                t = _gmt_minutes(ts)
        except (ValueError, InputError):
            raise InputError(f"bad time {ts!r} (expected YYYY-MM-DD HH:MM in GMT)", file=f,
                             line=ln) from None
        kind = cells[ik].lower()
        if kind not in ("slack", "flood", "ebb"):
            raise InputError(f"unknown event {cells[ik]!r} (slack, flood or ebb)", file=f, line=ln)
        sp = cells[isp]
        if kind == "slack":
            v = 0.0
        else:
            try:
                raw = float(sp)
            except ValueError:
                raise InputError(f"bad speed {sp!r} for a {kind} event", file=f, line=ln) from None
            if not math.isfinite(raw) or abs(raw) * scale > MAX_TIDAL_SPEED_MPS:
                raise InputError(f"speed {sp} {header[isp][len('speed '):] or ''} is not a tidal "
                                 f"current (at most {MAX_TIDAL_SPEED_MPS:g} m/s; check the "
                                 "column's units)", file=f, line=ln, field=header[isp])
            if raw != 0 and (raw > 0) != (kind == "flood"):
                disagree.append(ln)
            v = abs(raw) * scale * (1.0 if kind == "flood" else -1.0)
        if events and t <= events[-1].t:
            raise InputError(f"event times not increasing ({ts} after "
                             f"{iso_utc(events[-1].t)})", file=f, line=ln)
        events.append(TideEvent(t, kind, v, ln))
    if header is None or not events:
        raise InputError("no events in table", file=f)
    return events, disagree


class EventTide:
    """Smooth signed major-axis speed through every slack (0) and maximum (spec §4.4).

    ``shape='cosine'``: quarter-cosine between slack and strength, raised cosine between two
    same-sign maxima; ``shape='pchip'``: monotone cubic through the same knots. Queries outside
    the table raise InputError unless ``extrapolate='zero'``."""

    def __init__(self, events: list[TideEvent], *, shape: str = "cosine",
                 extrapolate: str = "error", source: str | None = None):
        self.source, self.shape, self.extrapolate = source, shape, extrapolate
        knots_t, knots_v, kinds = [], [], []
        n_inserted = n_double_slack = 0
        for k, ev in enumerate(events):
            if k:
                prev = events[k - 1]
                if prev.kind != "slack" and ev.kind != "slack" and (prev.v > 0) != (ev.v > 0):
                    # opposite maxima without slack: put one where the straight join crosses 0
                    tc = prev.t + (ev.t - prev.t) * prev.v / (prev.v - ev.v)
                    knots_t.append(tc), knots_v.append(0.0), kinds.append("slack")
                    n_inserted += 1
                if prev.kind == "slack" and ev.kind == "slack":
                    n_double_slack += 1
            knots_t.append(ev.t), knots_v.append(ev.v), kinds.append(ev.kind)
        if n_inserted or n_double_slack:
            warnings.warn(f"{source}: {n_inserted} slack(s) inserted between opposite maxima, "
                          f"{n_double_slack} slack-slack interval(s) held at zero", stacklevel=2)
        self.t = knots_t
        self.v = knots_v
        self.kinds = kinds
        self.gaps = [(a.t, b.t, b.line) for a, b in zip(events, events[1:])
                     if b.t - a.t > MAX_EVENT_GAP_S]
        self.t_first, self.t_last = knots_t[0], knots_t[-1]
        # per-interval type: 0 rise sin, 1 fall cos, 2 raised cosine, 3 zero
        seg = []
        for k in range(len(knots_t) - 1):
            a, b = kinds[k], kinds[k + 1]
            if a == "slack" and b == "slack":
                seg.append(3)
            elif a == "slack":
                seg.append(0)
            elif b == "slack":
                seg.append(1)
            else:
                seg.append(2)
        self.seg = seg
        self._pp = None
        if shape == "pchip":
            from scipy.interpolate import PchipInterpolator
            p = PchipInterpolator(np.array(knots_t) - knots_t[0], np.array(knots_v))
            self._pp = p.c.T.tolist()  # per interval [c3, c2, c1, c0] in (t - t_k)
        elif shape != "cosine":
            raise InputError(f"unknown shape {shape!r} (cosine or pchip)", file=source)

    def time_span_unix(self):
        """(first, last) Unix time the table answers for, None when it extrapolates (zero)."""
        return None if self.extrapolate == "zero" else (self.t_first, self.t_last)

    def gaps_unix(self) -> list[tuple[float, float]]:
        """Spans inside the table with no events (holes it would otherwise interpolate across)."""
        return [(a, b) for a, b, _ in self.gaps]

    def speed_major(self, unix_s: float) -> float:
        t = self.t
        if not (self.t_first <= unix_s <= self.t_last):
            if self.extrapolate == "zero":
                return 0.0
            raise InputError(f"time {iso_utc(unix_s)} outside the event table "
                             f"({iso_utc(self.t_first)} .. {iso_utc(self.t_last)})",
                             file=self.source)
        for a, b, line in self.gaps:        # none in a sound table
            if a < unix_s < b:
                raise InputError(f"time {iso_utc(unix_s)} falls in a {(b - a) / 86400:.1f}-day "
                                 f"gap of the event table ({iso_utc(a)} .. {iso_utc(b)})",
                                 file=self.source, line=line)
        k = bisect_right(t, unix_s) - 1
        if k >= len(self.seg):
            return self.v[-1]
        t0 = t[k]
        dt = t[k + 1] - t0
        if self._pp is not None:
            x = unix_s - t0
            c = self._pp[k]
            return ((c[0] * x + c[1]) * x + c[2]) * x + c[3]
        tau = (unix_s - t0) / dt
        s = self.seg[k]
        if s == 0:
            return self.v[k + 1] * math.sin(0.5 * math.pi * tau)
        if s == 1:
            return self.v[k] * math.cos(0.5 * math.pi * tau)
        if s == 2:
            v1 = self.v[k]
            return v1 + (self.v[k + 1] - v1) * 0.5 * (1.0 - math.cos(math.pi * tau))
        return 0.0

    def slack_times(self) -> list[float]:
        return [t for t, k in zip(self.t, self.kinds) if k == "slack"]


# --------------------------------------------------------------------------------------------
# events of a harmonic prediction and subordinate stations


def harmonic_events(fun, t0: float, t1: float, step_s: float = 360.0) -> list[TideEvent]:
    """Slack (zero crossings) and strength (local extrema: flood > 0, ebb < 0) events of a
    prediction ``fun(unix_s) -> m/s`` in [t0, t1], times refined to about a second."""
    ts = np.arange(t0, t1 + step_s, step_s)
    u = np.array([fun(float(t)) for t in ts])
    events = []
    for k in range(1, len(ts) - 1):
        a, b, c = u[k - 1], u[k], u[k + 1]
        kind = None
        if b > 0 and b >= a and b > c:
            kind = "flood"
        elif b < 0 and b <= a and b < c:
            kind = "ebb"
        if kind is None:
            continue
        lo, hi = ts[k - 1], ts[k + 1]  # golden-section on the bracketing interval
        sgn = 1.0 if kind == "flood" else -1.0
        g = 0.5 * (math.sqrt(5.0) - 1.0)
        x1, x2 = hi - g * (hi - lo), lo + g * (hi - lo)
        f1, f2 = sgn * fun(x1), sgn * fun(x2)
        while hi - lo > 1.0:
            if f1 > f2:
                hi, x2, f2 = x2, x1, f1
                x1 = hi - g * (hi - lo)
                f1 = sgn * fun(x1)
            else:
                lo, x1, f1 = x1, x2, f2
                x2 = lo + g * (hi - lo)
                f2 = sgn * fun(x2)
        tm = 0.5 * (lo + hi)
        events.append(TideEvent(tm, kind, fun(tm), 0))
    for tz in find_slacks(fun, t0, t1, step_s):
        events.append(TideEvent(tz, "slack", 0.0, 0))
    events.sort(key=lambda e: e.t)
    return events


def _hhmm(value, f, where):
    try:
        sign = -1.0 if value.strip().startswith("-") else 1.0
        h, m = value.strip().lstrip("+-").split(":")
        return sign * (int(h) * 3600 + int(m) * 60)
    except (AttributeError, ValueError):
        raise InputError(f"bad time offset {value!r} (expected +HH:MM)", file=f,
                         field=where) from None


@dataclass
class SubordinateStation:
    """NOAA subordinate current station: event offsets on a reference station."""
    id: str
    name: str
    reference: str
    flood_dt_s: float
    flood_mult: float
    flood_deg: float
    ebb_dt_s: float
    ebb_mult: float
    ebb_deg: float
    flood_begins_dt_s: float
    ebb_begins_dt_s: float
    source: str | None = None

    def events(self, ref: HarmonicStation, t0: float, t1: float) -> list[TideEvent]:
        """Reference events in [t0, t1] moved and scaled to this station (NOAA's method:
        each maximum gets its time offset and speed ratio, each slack the offset of the
        flood or ebb that begins there)."""
        pad = 6 * 3600.0  # offsets are a few hours: predict the reference a little wider
        out = []
        for ev in harmonic_events(ref.speed_major, t0 - pad, t1 + pad):
            if ev.kind == "flood":
                out.append(TideEvent(ev.t + self.flood_dt_s, "flood", ev.v * self.flood_mult, 0))
            elif ev.kind == "ebb":
                out.append(TideEvent(ev.t + self.ebb_dt_s, "ebb", ev.v * self.ebb_mult, 0))
            else:
                rising = ref.speed_major(ev.t + 60.0) > 0.0
                dt = self.flood_begins_dt_s if rising else self.ebb_begins_dt_s
                out.append(TideEvent(ev.t + dt, "slack", 0.0, 0))
        out.sort(key=lambda e: e.t)
        # different offsets can pull two events within a minute or reorder them: keep one
        clean = []
        for ev in out:
            if clean and ev.t - clean[-1].t < 60.0:
                continue
            clean.append(ev)
        return [e for e in clean if t0 - 3600.0 <= e.t <= t1 + 3600.0]


def load_subordinate_stations(path) -> dict[str, SubordinateStation]:
    path = Path(path)
    data = load_yaml(path)
    f = str(path)
    out = {}
    for k, st in enumerate(data.get("subordinate_stations", []) or []):
        where = f"subordinate_stations[{k}]"
        try:
            mf, me = st["max_flood"], st["max_ebb"]
            out[st["id"]] = SubordinateStation(
                id=st["id"], name=st.get("name", st["id"]), reference=st["reference_station"],
                flood_dt_s=_hhmm(mf["timeadd"], f, where), flood_mult=float(mf["speed_multiplier"]),
                flood_deg=float(mf["direction_deg_true"]), ebb_dt_s=_hhmm(me["timeadd"], f, where),
                ebb_mult=float(me["speed_multiplier"]), ebb_deg=float(me["direction_deg_true"]),
                flood_begins_dt_s=_hhmm(st["flood_begins_timeadd"], f, where),
                ebb_begins_dt_s=_hhmm(st["ebb_begins_timeadd"], f, where), source=f)
        except (KeyError, TypeError) as e:
            raise InputError(f"missing or bad key {e}", file=f, line=getattr(st, "line", None),
                             field=where) from None
    return out



def find_slacks(fun, t0: float, t1: float, step_s: float = 360.0) -> list[float]:
    """Zero crossings of fun(t) in [t0, t1] refined by bisection to < 1 s."""
    out = []
    ts = np.arange(t0, t1 + step_s, step_s)
    prev_t, prev_v = ts[0], fun(ts[0])
    for t in ts[1:]:
        v = fun(t)
        if prev_v == 0.0:
            out.append(prev_t)
        elif (prev_v < 0) != (v < 0) and v != 0.0:
            a, b, fa = prev_t, t, prev_v
            while b - a > 0.5:
                m = 0.5 * (a + b)
                fm = fun(m)
                if (fm < 0) == (fa < 0):
                    a, fa = m, fm
                else:
                    b = m
            out.append(0.5 * (a + b))
        prev_t, prev_v = t, v
    return out


def predict_series(station, start, hours: float, step_min: float) -> list[dict]:
    """Rows for ``augdrake currents predict --json`` (flood positive, east/north in m/s).

    ``station``: anything with ``speed_major(unix_s)``, ``flood_deg`` and ``ebb_deg``."""
    t0 = parse_utc(start)
    n = int(round(hours * 60.0 / step_min))
    df = math.radians(station.flood_deg if station.flood_deg is not None else 0.0)
    de = math.radians(station.ebb_deg if station.ebb_deg is not None else
                      (station.flood_deg or 0.0) + 180.0)
    out = []
    for k in range(n + 1):
        t = t0 + k * step_min * 60.0
        u = station.speed_major(t)
        d = df if u >= 0 else de
        out.append({"time": iso_utc(t), "speed_major_m_s": u,
                    "east_m_s": abs(u) * math.sin(d), "north_m_s": abs(u) * math.cos(d)})
    return out


class UnknownStation(InputError):
    """A station id the stations file does not have (the caller's field is at fault)."""


def load_station(path, station_id: str, nodal: str):
    """(reference station, None) for a reference id, (its reference station, subordinate
    station) for a subordinate id; only the stations asked for are validated."""
    subs = load_subordinate_stations(path)
    sub = subs.get(station_id)
    ref_id = sub.reference if sub is not None else station_id
    refs = load_harmonic_stations(path, nodal=nodal, only={ref_id})
    if ref_id not in refs:
        if sub is not None:
            raise InputError(f"subordinate station {station_id!r} names reference station "
                             f"{ref_id!r}, which the file does not have", file=str(path))
        data = load_yaml(path)
        have = [st.get("id") for st in data.get("reference_stations", []) or []
                if isinstance(st, dict)] + list(subs)
        raise UnknownStation(f"no station {station_id!r} (have {', '.join(map(str, have))})",
                             file=str(path))
    ref = refs[ref_id]
    ref.nodal = nodal
    return ref, sub


class _SubordinatePrediction:
    def __init__(self, sub, tide):
        self.id, self.name, self.tide = sub.id, sub.name, tide
        self.flood_deg, self.ebb_deg = sub.flood_deg, sub.ebb_deg

    def speed_major(self, unix_s):
        return self.tide.speed_major(unix_s)


def predict_station(path, station_id: str, start, hours: float, step_min: float,
                    *, nodal: str = "auto") -> list[dict]:
    """``predict_series`` for a reference or subordinate station of a stations file."""
    ref, sub = load_station(path, station_id, nodal)
    if sub is None:
        return predict_series(ref, start, hours, step_min)
    t0 = parse_utc(start)
    tide = EventTide(sub.events(ref, t0 - 86400.0, t0 + hours * 3600.0 + 86400.0),
                     source=str(path))
    return predict_series(_SubordinatePrediction(sub, tide), start, hours, step_min)


__all__ = ["KNOT", "parse_utc", "iso_utc", "astronomical_arguments", "nodal_fu", "equilibrium_V",
           "yearly_v0u_f", "constituent_speed", "KNOWN_CONSTITUENTS", "HarmonicStation",
           "Constituent", "load_harmonic_stations", "load_station", "read_event_table", "EventTide", "TideEvent",
           "find_slacks", "predict_series", "predict_station", "harmonic_events", "SubordinateStation",
           "load_subordinate_stations"]
