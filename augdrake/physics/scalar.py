"""Math namespaces so one physics implementation serves float, AutoDiffXd and Expression.

Physics functions take ``m`` (one of these namespaces) as their first argument. The float
namespace is Python's ``math`` module, which is several times faster than dispatching through
pydrake; the generic one is ``pydrake.math``, whose functions overload float, AutoDiffXd and
symbolic Expression. Both run the *same* physics code, so there is no second model to keep equal.
"""

from __future__ import annotations

import math as _math
from types import SimpleNamespace

import pydrake.math as _dm

FLOAT = SimpleNamespace(
    sin=_math.sin, cos=_math.cos, tan=_math.tan, atan2=_math.atan2, asin=_math.asin,
    sqrt=_math.sqrt, exp=_math.exp, log=_math.log, min=min, max=max, abs=abs,
    is_float=True,
)

GENERIC = SimpleNamespace(
    sin=_dm.sin, cos=_dm.cos, tan=_dm.tan, atan2=_dm.atan2, asin=_dm.asin,
    sqrt=_dm.sqrt, exp=_dm.exp, log=_dm.log, min=_dm.min, max=_dm.max, abs=_dm.abs,
    is_float=False,
)


def math_for(T) -> SimpleNamespace:
    """The namespace for Drake scalar type ``T`` (float, AutoDiffXd or Expression)."""
    return FLOAT if T is float else GENERIC


def clip(m, x, lo, hi):
    return m.min(m.max(x, lo), hi)
