"""Argument types for numbers with a range: a value out of range is argparse's one-line usage
error (exit status 2) naming the option, not a failure deep inside a run."""

from __future__ import annotations

import argparse
import math


def _number(kind, low: float, strict: bool):
    def parse(text: str):
        try:
            v = kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError(
                f"expected {'an integer' if kind is int else 'a number'}, got {text!r}") from None
        if not math.isfinite(v):
            raise argparse.ArgumentTypeError(f"expected a finite number, got {text}")
        if v < low or (strict and v == low):
            raise argparse.ArgumentTypeError(f"must be {'>' if strict else '>='} {low:g}, "
                                             f"got {text}")
        return v
    parse.__name__ = kind.__name__      # argparse names the type in its messages
    return parse


positive_float = _number(float, 0.0, strict=True)
nonnegative_float = _number(float, 0.0, strict=False)
positive_int = _number(int, 0, strict=True)
nonnegative_int = _number(int, 0, strict=False)
