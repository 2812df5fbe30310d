"""Geodetic <-> local NED through pyproj: the only place that knows WGS84.

Horizontal positions use the azimuthal-equidistant projection on the WGS84 ellipsoid centred at
the mission origin (distances and bearings from the origin are exact; distortion is < 1e-4 over
100 km), never Web-Mercator metres. The vertical NED axis is depth below the sea surface, kept
separate from the ellipsoid on purpose: a glider's depth is measured from the surface, not from
a tangent plane that drops away with the Earth's curvature.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import lru_cache

import numpy as np
from pyproj import Geod, Transformer
from pyproj.enums import TransformDirection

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
        object.__setattr__(self, "_tf", _from_wgs84(crs))

    def to_ne(self, lat_deg, lon_deg):
        """(lat, lon) in degrees -> (north, east) in metres."""
        e, n = self._tf.transform(np.asarray(lon_deg, float), np.asarray(lat_deg, float))
        return n, e

    def to_latlon(self, north, east):
        """(north, east) in metres -> (lat, lon) in degrees."""
        lon, lat = self._tf.transform(np.asarray(east, float), np.asarray(north, float),
                                      direction=TransformDirection.INVERSE)
        return lat, lon


@lru_cache(maxsize=None)
def _from_wgs84(crs: str) -> Transformer:
    """The WGS84 lon/lat -> ``crs`` transformer, one per CRS text: making one costs ~80 ms
    (PROJ's database search for the operation), and every frame of a mission (scenario,
    navigation, the controller's own at mission start, DEM, logs) has the same origin. A
    Transformer is thread-safe (pyproj >= 3.1), and the same text gives the same operation, so
    sharing one changes no number."""
    return Transformer.from_crs("EPSG:4326", crs, always_xy=True)


def distance_m(lat1, lon1, lat2, lon2):
    """Geodesic distance on WGS84 (m)."""
    return WGS84.inv(lon1, lat1, lon2, lat2)[2]


# UTM latitude bands C..X (no I, O): 8 degrees each from 80 S; X spans 72-84 N.
UTM_BANDS = "CDEFGHJKLMNPQRSTUVWX"


def utm_band_letter(zc: int) -> str | None:
    """The band letter of Slocum's ``utm_zc`` byte: the letter's index from 'A' = 0, so the
    masterdata default 19 is 'T' (with zone ``utm_zd`` 19: 19T, New England). None when the
    index is not a UTM band (A, B, I, O, Y, Z or out of range)."""
    zc = int(zc)
    if not 0 <= zc < 26:
        return None
    letter = chr(ord("A") + zc)
    return letter if letter in UTM_BANDS else None


def check_utm(zd, zc) -> str | None:
    """A problem with a UTM zone number / Slocum band byte, or None."""
    if int(zd) != zd or not 1 <= int(zd) <= 60:
        return f"utm_zd {zd:g} is not a UTM zone (1..60)"
    if int(zc) != zc or utm_band_letter(zc) is None:
        return (f"utm_zc {zc:g} is not a UTM latitude band (the letter's index from A = 0: "
                f"C = 2 .. X = 23, no I or O; e.g. T = 19)")
    return None


def utm_band_latitudes(letter: str) -> tuple[float, float]:
    i = UTM_BANDS.index(letter)
    lo = -80.0 + 8.0 * i
    return lo, (84.0 if letter == "X" else lo + 8.0)


@lru_cache(maxsize=None)
def _utm_transformer(zone: int, south: bool) -> Transformer:
    # WGS 84 / UTM zone N: EPSG 32601..32660 (north), 32701..32760 (south)
    return Transformer.from_crs(f"EPSG:{(32700 if south else 32600) + zone}", "EPSG:4326",
                                always_xy=True)


def utm_to_latlon(zd: int, zc: int, easting_m: float, northing_m: float) -> tuple[float, float]:
    """(lat, lon) in degrees of a WGS84 UTM position; the hemisphere comes from the band (N and
    above: north, northing from the equator; C..M: south, false northing 10,000 km)."""
    problem = check_utm(zd, zc)
    if problem:
        raise ValueError(problem)
    south = utm_band_letter(zc) < "N"
    lon, lat = _utm_transformer(int(zd), south).transform(float(easting_m), float(northing_m))
    return lat, lon
