"""Geodetic <-> local NED through pyproj: the only place that knows WGS84.

Horizontal positions use the azimuthal-equidistant projection on the WGS84 ellipsoid centred at
the mission origin (distances and bearings from the origin are exact; distortion is < 1e-4 over
100 km), never Web-Mercator metres. The vertical NED axis is depth below the sea surface, kept
separate from the ellipsoid on purpose: a glider's depth is measured from the surface, not from
a tangent plane that drops away with the Earth's curvature.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from pyproj import Geod, Transformer

WGS84 = Geod(ellps="WGS84")


@dataclass(frozen=True)
class LocalFrame:
    """Local NED frame at the mission origin (lat0, lon0)."""
    lat0_deg: float
    lon0_deg: float
    _tf: Transformer = field(init=False, repr=False, compare=False)

    def __post_init__(self):
        if not (-90.0 < self.lat0_deg < 90.0 and -180.0 <= self.lon0_deg <= 360.0):
            raise ValueError(f"bad mission origin lat={self.lat0_deg} lon={self.lon0_deg}")
        crs = (f"+proj=aeqd +lat_0={self.lat0_deg} +lon_0={self.lon0_deg} +x_0=0 +y_0=0 "
               "+ellps=WGS84 +units=m +no_defs")
        object.__setattr__(self, "_tf", Transformer.from_crs("EPSG:4326", crs, always_xy=True))

    def to_ne(self, lat_deg, lon_deg):
        """(lat, lon) in degrees -> (north, east) in metres."""
        e, n = self._tf.transform(np.asarray(lon_deg, float), np.asarray(lat_deg, float))
        return n, e

    def to_latlon(self, north, east):
        """(north, east) in metres -> (lat, lon) in degrees."""
        lon, lat = self._tf.transform(np.asarray(east, float), np.asarray(north, float),
                                      direction="INVERSE")
        return lat, lon


def distance_m(lat1, lon1, lat2, lon2):
    """Geodesic distance on WGS84 (m)."""
    return WGS84.inv(lon1, lat1, lon2, lat2)[2]
