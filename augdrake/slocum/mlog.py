"""The mission log: every cycle's m_/c_/x_/cc_final_/dc_ values written as a dba file as the
mission runs, plus the behavior-transition log (``<name>.log``) with one line per event."""

from __future__ import annotations

import math
from operator import itemgetter
from pathlib import Path

from ..io.dba import DbaWriter
from . import defaults as D

LOGGED_PREFIXES = ("m_", "c_", "x_", "cc_final_", "dc_", "u_mission_param_", "sci_", "xs_")


class MissionLog:
    """Open after (or at) the first engine step; call ``record(engine)`` after every step."""

    def __init__(self, directory, engine, *, name: str | None = None, every: int = 1,
                 glider: str | None = None):
        self.dir = Path(directory)
        self.every = max(1, int(every))
        name = name or engine.mission.name
        s = engine.s
        self.names = ["m_present_time"] + sorted(
            k for k in s if k.startswith(LOGGED_PREFIXES) and k != "m_present_time")
        units = [D.SENSORS[k].unit if k in D.SENSORS else "nodim" for k in self.names]
        self.dba = DbaWriter(self.dir / f"{name}.dba", self.names, units,
                             mission_name=Path(engine.mission.path).name,
                             glider=engine.mission.glider_name or glider or "augdrake",
                             open_time_unix=engine.epoch)
        self.events = open(self.dir / f"{name}.log", "w")
        self._k = 0
        # one C call for the ~150 values of a row (the names were keys of s when the log
        # opened and stay so; a missing one falls back to NaN below)
        self._row = itemgetter(*self.names) if len(self.names) > 1 else \
            (lambda s, k=self.names[0]: (s[k],))

    def record(self, engine) -> None:
        if not engine.stepped:
            return                      # a skipped call (15 s abort cycle): nothing new
        for t, text in engine.events:
            self.events.write(f"{engine.epoch + t:.3f} {t:10.1f} {text}\n")
        if self._k % self.every == 0:
            s = engine.s
            try:
                row = self._row(s)
            except KeyError:
                row = [s.get(k, math.nan) for k in self.names]
            self.dba.write_row(row)
        self._k += 1
        if self._k % self.dba.flush_every == 0:
            self.events.flush()         # readable during the run, like the dba

    def close(self) -> None:
        self.dba.close()
        self.events.close()
