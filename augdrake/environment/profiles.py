"""Depth tables: current profiles (spec environment §3) and 1-D depth -> value tables.

Readers for the augdrake profile CSV (§3.2), the inline YAML form, and the earlier simulator's
3-header-line CSV (§3.1, read-only import: the caller must say whether the file holds
velocities or a tidal depth ratio). Files use ENU names; the one conversion to NED is here
(``vd = -up``). Lookups are binary searches on plain Python lists (a few hundred ns), never a
linear scan with a stale index.
"""

from __future__ import annotations

import csv
import math
from bisect import bisect_right
from pathlib import Path

from ..errors import InputError, read_input_text
from .tidal import parse_utc

_NAN = float("nan")


class DepthTable:
    """value(depth), linear (``interp='linear'``) or monotone cubic (``'pchip'``: C1, no
    overshoot; fewer integrator steps for a vehicle crossing a finely tabulated profile, whose
    linear interpolant has a slope jump at every row); held above the first and (by default)
    below the last row."""

    def __init__(self, depth: list[float], value: list[float], *, below: str = "hold",
                 source: str | None = None, name: str = "value", interp: str = "linear"):
        if len(depth) != len(value) or not depth:
            raise InputError(f"{name}: depth and value lists must be non-empty and of equal "
                             "length", file=source)
        for k in range(1, len(depth)):
            if not depth[k] > depth[k - 1]:
                raise InputError(f"{name}: depths must increase (row {k + 1}: {depth[k]} after "
                                 f"{depth[k - 1]})", file=source)
        if below not in ("hold", "zero", "error"):
            raise InputError(f"below must be hold, zero or error, got {below!r}", file=source)
        self.d = [float(x) for x in depth]
        self.v = [float(x) for x in value]
        self.below, self.source, self.name = below, source, name
        self.dmax = self.d[-1]
        if interp not in ("linear", "pchip"):
            raise InputError(f"interp must be linear or pchip, got {interp!r}", file=source)
        self._c = None
        if interp == "pchip" and len(self.d) > 2:
            from scipy.interpolate import PchipInterpolator
            self._c = PchipInterpolator(self.d, self.v).c.T.tolist()  # [c3, c2, c1, c0] per row

    def __call__(self, depth: float) -> float:
        d = self.d
        if depth <= d[0]:
            return self.v[0]
        if depth >= self.dmax:
            if depth > self.dmax:
                if self.below == "zero":
                    return 0.0
                if self.below == "error":
                    raise InputError(f"depth {depth:.1f} m below the deepest {self.name} row "
                                     f"({self.dmax} m)", file=self.source)
            return self.v[-1]
        k = bisect_right(d, depth) - 1
        d0 = d[k]
        if self._c is not None:
            c = self._c[k]
            x = depth - d0
            return ((c[0] * x + c[1]) * x + c[2]) * x + c[3]
        v0 = self.v[k]
        return v0 + (self.v[k + 1] - v0) * (depth - d0) / (d[k + 1] - d0)


def _fill_missing(depth, vals):
    """Drop blank cells of one component (the table then interpolates across them)."""
    dd = [d for d, v in zip(depth, vals) if not math.isnan(v)]
    vv = [v for v in vals if not math.isnan(v)]
    return dd, vv


class CurrentProfile:
    """Depth (and optionally time) dependent current, NED out.

    ``groups``: list of (t_s, depth[], east[], north[], up[]) with NaN for blank cells; time in
    seconds since the scenario epoch (None for a steady profile)."""

    def __init__(self, groups, *, below="hold", source=None, interp="linear"):
        self.source = source
        self.times = []
        self.tables = []  # per group: (north, east, down) DepthTables
        for t, depth, east, north, up in groups:
            comps = []
            for name, vals, sign in (("north_mps", north, 1.0), ("east_mps", east, 1.0),
                                     ("up_mps", up, -1.0)):
                dd, vv = _fill_missing(depth, vals)
                if not dd:
                    if name == "up_mps":
                        dd, vv = [0.0], [0.0]
                    else:
                        raise InputError(f"column {name} has no values"
                                         + (f" at time {t}" if t is not None else ""), file=source)
                comps.append(DepthTable(dd, [sign * v for v in vv], below=below, source=source,
                                        name=name, interp=interp))
            self.times.append(t)
            self.tables.append(comps)
        self.steady = self.times == [None]
        if not self.steady:
            for k in range(1, len(self.times)):
                if not self.times[k] > self.times[k - 1]:
                    raise InputError("profile times must increase", file=source)

    def velocity_ned(self, t, n, e, d):
        if self.steady:
            a, b, c = self.tables[0]
            return a(d), b(d), c(d)
        ts = self.times
        if t <= ts[0]:
            a, b, c = self.tables[0]
            return a(d), b(d), c(d)
        if t >= ts[-1]:
            a, b, c = self.tables[-1]
            return a(d), b(d), c(d)
        k = bisect_right(ts, t) - 1
        w = (t - ts[k]) / (ts[k + 1] - ts[k])
        p, q = self.tables[k], self.tables[k + 1]
        return tuple((1 - w) * p[i](d) + w * q[i](d) for i in range(3))


def _num(cell, f, ln, col, allow_blank):
    if cell == "":
        if allow_blank:
            return _NAN
        raise InputError(f"blank cell in column {col}", file=f, line=ln)
    try:
        x = float(cell)
    except ValueError:
        raise InputError(f"not a number in column {col}: {cell!r}", file=f, line=ln) from None
    if not math.isfinite(x):
        raise InputError(f"non-finite value in column {col}", file=f, line=ln)
    return x


_PROFILE_COLS = ("depth_m", "east_mps", "north_mps", "up_mps", "time_s", "time_utc")


def read_profile_csv(path, *, epoch_unix: float | None = None, below: str = "hold",
                     interp: str = "linear") -> CurrentProfile:
    """augdrake profile CSV (spec §3.2). Unknown columns are an error, so a legacy file cannot
    be read by accident."""
    path = Path(path)
    f = str(path)
    text = read_input_text(path)
    header = None
    rows = []
    for ln, row in enumerate(csv.reader(text.splitlines()), start=1):
        cells = [c.strip() for c in row]
        if not any(cells):
            continue
        if cells[0].startswith("#"):
            continue
        if header is None:
            header = [c.lower() for c in cells]
            for c in header:
                if c not in _PROFILE_COLS:
                    raise InputError(f"unknown column {c!r} (expected {', '.join(_PROFILE_COLS)};"
                                     " a legacy 3-header-line file needs format: legacy)",
                                     file=f, line=ln)
            for c in ("depth_m", "east_mps", "north_mps"):
                if c not in header:
                    raise InputError(f"missing column {c}", file=f, line=ln)
            if len(set(header)) != len(header):
                raise InputError("duplicate column", file=f, line=ln)
            if "time_s" in header and "time_utc" in header:
                raise InputError("give time_s or time_utc, not both", file=f, line=ln)
            continue
        if len(cells) != len(header):
            raise InputError(f"expected {len(header)} cells, got {len(cells)}", file=f, line=ln)
        rec = dict(zip(header, cells))
        t = None
        if "time_s" in rec:
            t = _num(rec["time_s"], f, ln, "time_s", False)
        elif "time_utc" in rec:
            if epoch_unix is None:
                raise InputError("time_utc profiles need the scenario start time", file=f, line=ln)
            try:
                t = parse_utc(rec["time_utc"]) - epoch_unix
            except InputError as e:
                raise InputError(e.message, file=f, line=ln) from None
        d = _num(rec["depth_m"], f, ln, "depth_m", False)
        if d < 0:
            raise InputError(f"depth_m must be >= 0 (down), got {d}", file=f, line=ln)
        rows.append((ln, t, d, _num(rec["east_mps"], f, ln, "east_mps", True),
                     _num(rec["north_mps"], f, ln, "north_mps", True),
                     _num(rec.get("up_mps", ""), f, ln, "up_mps", True) if "up_mps" in rec
                     else 0.0))
    if header is None or not rows:
        raise InputError("no header or no data rows", file=f)
    return _group_rows(rows, f, below, interp)


def _group_rows(rows, f, below, interp="linear"):
    groups = []
    cur = None
    for ln, t, d, e, n, u in rows:
        if cur is None or t != cur[0]:
            if cur is not None and t is not None and cur[0] is not None and t < cur[0]:
                raise InputError(f"time {t} s goes back (rows grouped by increasing time)",
                                 file=f, line=ln)
            cur = [t, [], [], [], [], []]
            groups.append(cur)
        if cur[1] and not d > cur[1][-1]:
            kind = "duplicate" if d == cur[1][-1] else "non-monotonic"
            raise InputError(f"{kind} depth {d} m (after {cur[1][-1]} m); depths must increase",
                             file=f, line=ln)
        cur[1].append(d), cur[2].append(e), cur[3].append(n), cur[4].append(u), cur[5].append(ln)
    return CurrentProfile([(g[0], g[1], g[2], g[3], g[4]) for g in groups], below=below, source=f,
                          interp=interp)


def profile_from_lists(depth_m, east_mps, north_mps, up_mps=None, *, below="hold",
                       source=None, interp="linear") -> CurrentProfile:
    """The inline YAML form (spec §3.2); None entries are blank cells."""
    n = len(depth_m)
    up = up_mps if up_mps is not None else [0.0] * n
    if not (len(east_mps) == len(north_mps) == len(up) == n) or n == 0:
        raise InputError("profile lists depth_m, east_mps, north_mps[, up_mps] must have equal "
                         "non-zero length", file=source)
    def conv(x):
        return _NAN if x is None else float(x)
    rows = [(None, None, float(d), conv(e), conv(nn), conv(u))
            for d, e, nn, u in zip(depth_m, east_mps, north_mps, up)]
    for k in range(1, n):
        if not rows[k][2] > rows[k - 1][2]:
            raise InputError(f"depth_m must increase (item {k}: {rows[k][2]})", file=source,
                             field="depth_m")
    return _group_rows(rows, source, below, interp)


def read_legacy_csv(path, meaning: str, interp: str = "linear"):
    """Earlier simulator's profile file: 3 header lines, then ``north,east,depth`` rows.

    ``meaning='velocity'`` -> CurrentProfile (north/east m/s, no vertical);
    ``meaning='ratio'`` -> DepthTable of the North column as the tidal depth ratio (the East
    column is ignored: in the shipped sample it was a row counter)."""
    if meaning not in ("velocity", "ratio"):
        raise InputError("legacy profile needs meaning: velocity or ratio")
    path = Path(path)
    f = str(path)
    lines = read_input_text(path).splitlines()
    if len(lines) < 4:
        raise InputError("legacy profile needs 3 header lines and data rows", file=f)
    # The old loader skipped 3 lines blindly; a file with only 2 would lose a data row.
    if not lines[0].lstrip().startswith("#"):
        raise InputError("line 1 must be the '# Information' header line", file=f, line=1)
    third = lines[2].strip().strip('"').strip()
    if not third.startswith("#"):
        raise InputError("line 3 must be the '# Data (...)' header line (is a header line "
                         "missing?)", file=f, line=3)
    north, east, depth = [], [], []
    for ln, row in enumerate(csv.reader(lines[3:]), start=4):
        cells = [c.strip() for c in row]
        if not any(cells):
            continue
        if len(cells) < 3:
            raise InputError(f"expected north,east,depth, got {len(cells)} cells", file=f, line=ln)
        n, e, d = (_num(c, f, ln, name, False) for c, name in zip(cells[:3],
                                                                 ("north", "east", "depth")))
        if depth and not d > depth[-1]:
            raise InputError(f"non-monotonic depth {d} m after {depth[-1]} m", file=f, line=ln)
        north.append(n), east.append(e), depth.append(d)
    if meaning == "ratio":
        return DepthTable(depth, north, source=f, name="tide ratio", interp=interp)
    return CurrentProfile([(None, depth, east, north, [0.0] * len(depth))], source=f,
                          interp=interp)


def csv_table_rows(path, columns):
    """(line, cells) of a small CSV table whose header must be exactly ``columns`` (case-
    insensitive); blank and ``#`` lines skipped, each row checked for its cell count."""
    f = str(path)
    header = None
    for ln, row in enumerate(csv.reader(read_input_text(path).splitlines()), start=1):
        cells = [c.strip() for c in row]
        if not any(cells) or cells[0].startswith("#"):
            continue
        if header is None:
            header = [c.lower() for c in cells]
            if header != list(columns):
                raise InputError(f"header must be {','.join(columns)}", file=f, line=ln)
            continue
        if len(cells) != len(columns):
            raise InputError(f"expected {len(columns)} cells, got {len(cells)}", file=f,
                             line=ln)
        yield ln, cells


def read_depth_value_csv(path, value_col: str):
    """Two-column table ``depth_m,<value_col>`` (e.g. a tide ratio or density profile)."""
    f = str(path)
    depth, val = [], []
    for ln, cells in csv_table_rows(path, ("depth_m", value_col)):
        d = _num(cells[0], f, ln, "depth_m", False)
        if depth and not d > depth[-1]:
            raise InputError(f"non-monotonic depth {d} m after {depth[-1]} m", file=f, line=ln)
        depth.append(d), val.append(_num(cells[1], f, ln, value_col, False))
    if not depth:
        raise InputError("no data rows", file=f)
    return DepthTable(depth, val, source=f, name=value_col)
