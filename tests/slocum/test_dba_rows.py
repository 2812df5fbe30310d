"""The dba writer keeps each column's text between rows and formats only changed values: the
rows must be byte for byte what one printf of the whole row gives."""

import math
import random

import numpy as np

from augdrake.io.dba import DbaWriter


def _whole_row(units, row):
    fmt = " ".join("%.15g" if u == "timestamp" else "%.7g" for u in units) + " \n"
    return (fmt % tuple(row)).replace("nan", "NaN")


def test_rows_equal_the_whole_row_printf_through_repeats_signed_zero_and_nan(tmp_path):
    rng = random.Random(3)
    units = ["timestamp"] + ["m"] * 11
    # values that compare equal but print differently (0.0 / -0.0), NaN (never == itself),
    # ints and bools among floats, numpy scalars, and values held over several rows
    pool = [0.0, -0.0, math.nan, -math.nan, math.inf, -math.inf, 1, True, False,
            np.float64(2.5), np.float32(0.1), 1e-300, 12.3456789, 1767225600.123456]
    rows, row = [], [rng.choice(pool) for _ in units]
    for k in range(400):
        row = list(row)
        for i in rng.sample(range(len(units)), rng.randint(0, 4)):
            row[i] = rng.choice(pool) if rng.random() < 0.7 else rng.uniform(-1e4, 1e4)
        rows.append(row)
    rows.insert(200, [None] * len(units))        # a row the packed path cannot take
    rows.insert(300, [1.0, 2.0])                  # a short one
    p = tmp_path / "x.dba"
    with DbaWriter(p, [f"c{i}" for i in range(len(units))], units) as w:
        for r in rows:
            w.write_row(r)
    body = p.read_text().splitlines(keepends=True)[17:]
    expected = [_whole_row(units, r) if len(r) == len(units) and None not in r else None
                for r in rows]
    expected[200] = " ".join(["NaN"] * len(units)) + " \n"
    expected[300] = "1 2 \n"
    assert body == expected
    assert sum("-0 " in b for b in body) > 10 and sum("NaN" in b for b in body) > 10
