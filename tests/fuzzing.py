"""Shared pieces of the property-based fuzz tests (issue 23): seeded, bounded hypothesis
settings and a byte-level mutation strategy of a shipped file. Used by
tests/core/test_fuzz_readers.py and tests/slocum/test_fuzz_missions.py."""

from __future__ import annotations

import os

from hypothesis import HealthCheck, settings
from hypothesis import strategies as st

FUZZ = settings(max_examples=int(os.environ.get("AUGDRAKE_FUZZ_EXAMPLES", 60)), deadline=None,
                derandomize=True, database=None,
                suppress_health_check=[HealthCheck.function_scoped_fixture,
                                       HealthCheck.too_slow])

# Bytes that break parsers in interesting ways: delimiters, quotes, YAML indicators, digits and
# number syntax, control characters, non-UTF-8 and multi-byte sequences.
SPICE = [b",", b":", b" ", b"\n", b"\t", b"-", b"'", b'"', b"[", b"{", b"}", b"]", b"&", b"*",
         b"!", b"?", b"#", b"|", b">", b"%", b"0", b"9", b".", b"e", b"1e400", b"nan", b"-inf",
         b"\x00", b"\x1c", b"\xff", b"\xc3", b"\xe9", "\u00e9".encode(), b"!!int", b"~"]


@st.composite
def mutated(draw, source: bytes, max_edits: int = 4, spice=SPICE):
    """``source`` with a few deletions, insertions and replacements at drawn positions."""
    data = bytearray(source)
    for _ in range(draw(st.integers(1, max_edits))):
        i = draw(st.integers(0, len(data)))
        op = draw(st.sampled_from(["insert", "delete", "replace", "truncate"]))
        piece = draw(st.sampled_from(spice) | st.binary(min_size=1, max_size=3))
        if op == "insert":
            data[i:i] = piece
        elif op == "delete":
            del data[i:i + draw(st.integers(1, 40))]
        elif op == "replace":
            data[i:i + len(piece)] = piece
        else:
            del data[i:]
    return bytes(data)
