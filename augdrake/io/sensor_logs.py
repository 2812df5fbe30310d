"""Range-sensor logs: every ping of an altimeter, DVL or multibeam written to CSV as the run goes.

The logs are ping hooks (``RangeSensor.add_ping_hook``): called inside the sensor's update
event with the plant state the ping saw, so each row is the sample at its own instant, with the
truth of that instant beside it where it helps scoring. (A Drake publish event at the same time
would see the value held from the previous ping: Drake handles an instant's publishes at the end
of the step that reaches it, before that instant's updates.)

Rows are buffered and flushed every couple of seconds of wall time (``TrajectoryWriter``), so an
interrupted run keeps its pings; ``close()`` after the run.

* ``altimeter.csv``: time, altitude_m (slant range of the cone return, NaN when invalid),
  altitude_valid.
* ``dvl.csv``: time, the velocity of the transducer (body FRD, m/s: over ground in bottom track,
  through the water in water track), valid, mode (0 none, 1 bottom, 2 water track), altitude_m,
  the 4 beam ranges, and the true body velocity over ground of the vehicle (u, v, w).
* ``multibeam_soundings.csv``: one row per beam with a return: time, beam index, slant range,
  the seafloor point in NED (north, east, depth) and WGS84 (latitude, longitude).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from .trajectory import TrajectoryWriter

ALTIMETER_COLUMNS = ("time", "altitude_m", "altitude_valid")
DVL_COLUMNS = ("time", "vx_m_s", "vy_m_s", "vz_m_s", "valid", "mode", "altitude_m",
               "range_1_m", "range_2_m", "range_3_m", "range_4_m",
               "true_u_m_s", "true_v_m_s", "true_w_m_s")
SOUNDING_COLUMNS = ("time", "beam", "range_m", "north", "east", "depth", "latitude",
                    "longitude")
FILE_NAMES = {"altimeter": "altimeter.csv", "dvl": "dvl.csv",
              "multibeam": "multibeam_soundings.csv"}


class _Log:
    def __init__(self, path, columns, latlon=None):
        self.path = Path(path)
        self._writer = TrajectoryWriter(self.path, columns=columns, latlon=latlon)
        self.pings = 0

    def close(self) -> None:
        self._writer.close()


class AltimeterLog(_Log):
    def __init__(self, path):
        super().__init__(path, ALTIMETER_COLUMNS)

    def __call__(self, t, state, altitude, valid):
        self.pings += 1
        self._writer.write((t, altitude, valid))


class DvlLog(_Log):
    def __init__(self, path):
        super().__init__(path, DVL_COLUMNS)

    def __call__(self, t, state, out, ranges):
        self.pings += 1
        self._writer.write((t, *out.tolist(), *ranges.tolist(),
                            float(state[6]), float(state[7]), float(state[8])))


class SoundingLog(_Log):
    """``frame``: the mission's LocalFrame (latitude/longitude filled per flush)."""

    def __init__(self, path, frame):
        super().__init__(path, SOUNDING_COLUMNS, latlon=frame.to_latlon)

    def __call__(self, t, state, ranges, points):
        self.pings += 1
        ok = np.flatnonzero(np.isfinite(ranges))
        if len(ok) == 0:
            return
        p = points.reshape(-1, 3)[ok]
        write, nan = self._writer.write, math.nan
        for i, r, (n, e, d) in zip(ok.tolist(), ranges[ok].tolist(), p.tolist()):
            write((t, i, r, n, e, d, nan, nan))


def attach_sensor_logs(sensors: dict, directory, frame) -> dict:
    """A log per range sensor of one vehicle (``sensors``: kind -> Altimeter / Dvl / Multibeam,
    as in ``VehicleHandles.sensors``), hooked to its pings and written under ``directory``.
    Returns kind -> log."""
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    make = {"altimeter": AltimeterLog, "dvl": DvlLog,
            "multibeam": lambda path: SoundingLog(path, frame)}
    logs = {}
    for kind, sensor in sensors.items():
        logs[kind] = make[kind](directory / FILE_NAMES[kind])
        sensor.add_ping_hook(logs[kind])
    return logs


__all__ = ["ALTIMETER_COLUMNS", "DVL_COLUMNS", "FILE_NAMES", "SOUNDING_COLUMNS", "AltimeterLog",
           "DvlLog", "SoundingLog", "attach_sensor_logs"]
