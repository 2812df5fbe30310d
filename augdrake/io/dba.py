"""Slocum ASCII ``dba`` files: header of ``key: value`` tags, three label lines (names, units,
bytes per value), then one row of space-separated values per cycle. Written as it goes, so an
interrupted run keeps its data, and readable by existing glider tools (dbdreader-style)."""

from __future__ import annotations

import io
import math
import struct
import time
from pathlib import Path

import numpy as np

from ..errors import InputError

_EIGHT_BYTE_UNITS = ("timestamp", "lat", "lon", "dtime")
_ONE_BYTE_UNITS = ("enum", "bool", "byte")


def sensor_bytes(unit: str) -> int:
    if unit in _EIGHT_BYTE_UNITS:
        return 8
    if unit in _ONE_BYTE_UNITS:
        return 1
    return 4


class DbaWriter:
    def __init__(self, path, names, units, *, mission_name="unknown.mi", glider="augdrake",
                 open_time_unix: float = 0.0, flush_every: int = 50):
        if len(names) != len(units):
            raise ValueError("names and units differ in length")
        self.path = Path(path)
        self.names = list(names)
        self.units = list(units)
        self.bytes = [sensor_bytes(u) for u in units]
        self._fmt = ["{:.15g}" if b == 8 else "{:.7g}" for b in self.bytes]
        # The whole row as one printf format: ~5x cheaper than a format() call per value
        # (rows of ~150 values every cycle). printf "%g" and format "g" share CPython's
        # float-to-string code, so the text is the same; NaN prints as "nan" and is renamed.
        self._row_fmt = " ".join("%.15g" if b == 8 else "%.7g" for b in self.bytes) + " \n"
        # Most of a mission log's ~200 columns hold their value from one cycle to the next
        # (~25 change per row): each column's text is kept and formatted again only when the
        # value's float64 bits change (bits, not ==: -0.0 prints "-0", NaN != NaN). "%g" of a
        # number is a function of float(value), which is what the packed bits are.
        self._pc = ["%.15g" if b == 8 else "%.7g" for b in self.bytes]
        self._pack = struct.Struct(f"={len(self.names)}d").pack
        self._bits = None
        self._text = None
        self.flush_every = flush_every
        self._n = 0
        stamp = time.strftime("%a_%b_%d_%H:%M:%S_%Y", time.gmtime(open_time_unix))
        tags = [
            ("dbd_label", "DBD_ASC(dinkum_binary_data_ascii)file"),
            ("encoding_ver", "2"),
            ("num_ascii_tags", "14"),
            ("all_sensors", "0"),
            ("filename", f"{glider}-{self.path.stem}"),
            ("the8x3_filename", self.path.stem[:8].upper()),
            ("filename_extension", "dba"),
            ("filename_label", f"{glider}-{self.path.stem}-dba(00000000)"),
            ("mission_name", mission_name.upper()),
            ("fileopen_time", stamp),
            ("sensors_per_cycle", str(len(self.names))),
            ("num_label_lines", "3"),
            ("num_segments", "1"),
            ("segment_filename_0", f"{glider}-{self.path.stem}"),
        ]
        self.path.parent.mkdir(parents=True, exist_ok=True)
        # A buffer that holds the rows between two flushes (~2 KB a row of ~200 columns):
        # the rows reach the file at each flush as before, in one write instead of one per
        # 8 KB (measured 2.9 -> 1.2 us CPU a row).
        self._f = open(self.path, "w", newline="\n",
                       buffering=max(io.DEFAULT_BUFFER_SIZE, 12 * len(self.names) * flush_every))
        for k, v in tags:
            self._f.write(f"{k}: {v}\n")
        self._f.write(" ".join(self.names) + " \n")
        self._f.write(" ".join(self.units) + " \n")
        self._f.write(" ".join(str(b) for b in self.bytes) + " \n")

    def write_row(self, values) -> None:
        values = tuple(values)
        try:
            bits = np.frombuffer(self._pack(*values), np.int64)
        except (struct.error, TypeError, OverflowError):
            self._bits = self._text = None
            self._write_row_whole(values)
        else:
            text, pc = self._text, self._pc
            if text is None:
                text = self._text = [pc[i] % v for i, v in enumerate(values)]
                for i, v in enumerate(values):
                    if v != v:
                        text[i] = "NaN"
            else:
                for i in (bits != self._bits).nonzero()[0].tolist():
                    v = values[i]
                    text[i] = pc[i] % v if v == v else "NaN"
            self._bits = bits
            self._f.write(" ".join(text) + " \n")
        self._n += 1
        if self._n % self.flush_every == 0:
            self._f.flush()

    def _write_row_whole(self, values) -> None:
        try:
            line = self._row_fmt % values
        except TypeError:       # None, a non-number or a short row: the per-value path
            self._write_row_slow(values)
        else:
            self._f.write(line.replace("nan", "NaN") if "nan" in line else line)

    def _write_row_slow(self, values) -> None:
        parts = []
        for fmt, v in zip(self._fmt, values):
            parts.append("NaN" if v is None or (isinstance(v, float) and math.isnan(v))
                         else fmt.format(v))
        self._f.write(" ".join(parts) + " \n")

    def close(self) -> None:
        if not self._f.closed:
            self._f.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def read_dba(path, columns=None):
    """(tags dict, names, units, data array rows x sensors). Bad files raise InputError.

    ``columns``: read only these sensors (those the file has, in this order): the rows are
    parsed straight from the file, so a 30-day log (~650,000 rows of ~150 values, ~0.6 GB of
    text) never sits in memory as text, only the selected columns as floats."""
    path = Path(path)
    try:
        f = open(path)
    except OSError as e:
        raise InputError(f"cannot read the dba: {e.strerror}", file=str(path))
    try:
        with f:
            return _read_dba(f, path, columns)
    except UnicodeDecodeError as e:
        raise InputError(f"cannot read the dba: {e}", file=str(path))


def _read_dba(f, path, columns):
    tags = {}
    i = 0                       # header lines consumed
    line = f.readline()
    while line and ":" in line and not line.startswith(" "):
        k, v = line.split(":", 1)
        if " " in k.strip():
            break
        tags[k.strip()] = v.strip()
        i += 1
        line = f.readline()
        if len(tags) == int(tags.get("num_ascii_tags", 10**6)):
            break
    try:
        n = int(tags["sensors_per_cycle"])
        nlabel = int(tags["num_label_lines"])
    except (KeyError, ValueError):
        raise InputError("not a dba file: missing sensors_per_cycle / num_label_lines tags",
                         file=str(path), line=i + 1)
    names = line.split()
    units = f.readline().split()
    if len(names) != n or len(units) != n:
        raise InputError(f"label lines list {len(names)} names and {len(units)} units, header "
                         f"says {n}", file=str(path), line=i + 1)
    for _ in range(nlabel - 2):
        f.readline()
    first = i + nlabel + 1                  # line number of the first row
    sel = list(range(n)) if columns is None else [names.index(c) for c in columns
                                                  if c in names]
    names, units = [names[j] for j in sel], [units[j] for j in sel]
    start = f.tell()
    try:        # numpy's C parser, streaming; the loop below names the bad line
        data = np.loadtxt(f, dtype=float, ndmin=2, usecols=sel if sel else None)
        if data.size == 0:
            data = data.reshape(0, len(sel))
        if data.shape[1] == len(sel):
            return tags, names, units, data
    except ValueError:
        pass
    f.seek(start)
    rows = []
    for j, ln in enumerate(f, start=first):
        parts = ln.split()
        if not parts:
            continue
        if len(parts) != n:
            raise InputError(f"row has {len(parts)} values, expected {n}", file=str(path),
                             line=j)
        try:
            rows.append([float(parts[k]) for k in sel])
        except ValueError:
            bad = next(parts[k] for k in sel if not _is_number(parts[k]))
            raise InputError(f"value {bad!r} is not a number", file=str(path), line=j)
    data = np.array(rows, dtype=float).reshape(len(rows), len(sel))
    return tags, names, units, data


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True
