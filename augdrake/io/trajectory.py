"""Trajectory logs written as the run goes (CSV, flushed), and CF NetCDF at the end.

An interrupted run keeps every row flushed so far; the NetCDF file is made from the CSV so
both always agree.
"""

from __future__ import annotations

import csv
import time
from pathlib import Path

import numpy as np

# (column, units, CF standard_name or None, long name)
COLUMNS = (
    ("time", "s", "time", "simulation time since the scenario start"),
    ("north", "m", None, "north of the mission origin"),
    ("east", "m", None, "east of the mission origin"),
    ("depth", "m", "depth", "depth of the centre of buoyancy"),
    ("latitude", "degrees_north", "latitude", "latitude (WGS84)"),
    ("longitude", "degrees_east", "longitude", "longitude (WGS84)"),
    ("roll", "degree", "platform_roll", "roll, + starboard down"),
    ("pitch", "degree", "platform_pitch", "pitch, + nose up"),
    ("heading", "degree", "platform_orientation", "true heading"),
    # through the water (body frame, relative to the current at the vehicle), as surge,
    # sway and heave mean in marine vehicle dynamics; over ground they would hold the current
    ("u", "m s-1", None, "body surge velocity through the water"),
    ("v", "m s-1", None, "body sway velocity through the water"),
    ("w", "m s-1", None, "body heave velocity through the water"),
    ("vertical_speed", "m s-1", None, "vertical speed, + up"),
    ("speed_through_water", "m s-1", "platform_speed_wrt_sea_water", "speed through water"),
    ("angle_of_attack", "degree", None, "angle of attack"),
    ("battery_position", "m", None, "battery offset, + forward"),
    ("ballast_volume", "m3", None, "ballast water volume V_b, + heavier"),
    ("fin_angle", "degree", None, "fin angle, + to starboard"),
    ("thrust", "N", None, "thruster force"),
    ("thruster_power", "W", None, "thruster electrical power"),
)
NAMES = tuple(c[0] for c in COLUMNS)

# The CSV header names each column with its unit (``depth_m``, ``pitch_deg``), so a file opened
# in a spreadsheet says what it holds; the reader gives the columns by quantity (``depth``).
_SUFFIX = {"s": "s", "m": "m", "degrees_north": "deg", "degrees_east": "deg",
           "degree": "deg", "m s-1": "m_s", "m3": "m3", "N": "N", "W": "W"}
# the surface vehicles' track (augdrake.run._SurfaceLog) shares the quantities above
_UNITS = {c[0]: c[1] for c in COLUMNS} | {"speed": "m s-1"}
HEADER = {name: f"{name}_{_SUFFIX[unit]}" for name, unit in _UNITS.items()}
_QUANTITY = {h: name for name, h in HEADER.items()}
HEADERS = tuple(HEADER[n] for n in NAMES)


class TrajectoryWriter:
    """Append rows to a CSV log (default: the glider trajectory columns); flushes at least
    every few seconds, so an interrupted run keeps what it logged.

    Rows are buffered between flushes and formatted in one go (one printf format per row).
    ``latlon``: a function (north array, east array) -> (lat array, lon array), e.g.
    ``LocalFrame.to_latlon``; the ``latitude``/``longitude`` columns of rows written with any
    value there are then filled from their ``north``/``east`` columns at flush time, one
    vectorized geodesy call per flush instead of one per row (the same numbers: the projection
    is evaluated point by point either way)."""

    def __init__(self, path: Path, columns=NAMES, flush_every_s: float = 2.0, latlon=None):
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._f = open(self.path, "w", newline="")
        # the header as csv quotes it, with units where the quantity is one of ours
        csv.writer(self._f).writerow([HEADER.get(c, c) for c in columns])
        self._f.flush()
        # csv.writer's excel dialect: comma separated, CRLF; numbers are never quoted.
        self._fmt = ",".join(["%.9g"] * len(columns)) + "\r\n"
        self._latlon = latlon
        if latlon is not None:
            cols = list(columns)
            self._ne = (cols.index("north"), cols.index("east"))
            self._ll = (cols.index("latitude"), cols.index("longitude"))
        self._rows = []
        self._flush_every = flush_every_s
        self._last_flush = time.monotonic()
        self.rows = 0

    def write(self, row):
        self._rows.append(row)
        self.rows += 1
        now = time.monotonic()
        if now - self._last_flush > self._flush_every:
            self.flush()
            self._last_flush = now

    def flush(self):
        rows = self._rows
        if rows:
            self._rows = []
            if self._latlon is not None:
                (i_n, i_e), (i_lat, i_lon) = self._ne, self._ll
                lat, lon = self._latlon(np.array([r[i_n] for r in rows]),
                                        np.array([r[i_e] for r in rows]))
                rows = [list(r) for r in rows]
                for r, a, b in zip(rows, np.atleast_1d(lat).tolist(),
                                   np.atleast_1d(lon).tolist()):
                    r[i_lat], r[i_lon] = a, b
            fmt = self._fmt
            self._f.write("".join([fmt % tuple(r) for r in rows]))
        self._f.flush()

    def close(self):
        if not self._f.closed:
            self.flush()
            self._f.close()


def read_trajectory_csv(path: Path) -> dict[str, np.ndarray]:
    """Columns by name; a trajectory header's ``depth_m`` is ``depth`` here (units: COLUMNS)."""
    # loadtxt's C parser, not genfromtxt: a 30-day log (650,000 rows) took genfromtxt tens of
    # seconds and ~1 GB of Python floats; the values are the same (both parse with strtod).
    import warnings
    with open(path) as f:
        names = [_QUANTITY.get(h, h) for h in f.readline().strip().split(",")]
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UserWarning)   # header only: no rows yet
            data = np.loadtxt(f, delimiter=",", ndmin=2)
    if data.size == 0:
        data = np.empty((0, len(names)))
    return {n: np.ascontiguousarray(data[:, i]) for i, n in enumerate(names)}


def write_trajectory_netcdf(csv_path: Path, nc_path: Path, *, vehicle: str, scenario: str,
                            start_utc: str, attrs: dict | None = None, data: dict | None = None):
    """CF-1.8 trajectory NetCDF (classic format, via scipy) from a trajectory CSV; ``data``:
    that CSV as ``read_trajectory_csv`` gives it, when the caller has read it already."""
    from scipy.io import netcdf_file

    d = read_trajectory_csv(csv_path) if data is None else data
    n = len(d["time"])
    units = {c[0]: c for c in COLUMNS}
    with netcdf_file(nc_path, "w", version=2) as nc:
        nc.Conventions = "CF-1.8"
        nc.featureType = "trajectory"
        nc.title = f"augdrake simulated trajectory of {vehicle}"
        nc.source = "augdrake (Drake systems-framework glider simulator)"
        nc.scenario = scenario
        for k, v in (attrs or {}).items():
            setattr(nc, k, str(v))
        nc.createDimension("time", n)
        for name in NAMES:
            var = nc.createVariable(name, "f8", ("time",))
            var[:] = d[name]
            _, unit, std, long = units[name]
            var.units = f"seconds since {start_utc}" if name == "time" else unit
            var.long_name = long
            if std:
                var.standard_name = std
            if name == "depth":
                var.positive = "down"
