"""Water properties at the vehicle: in-situ density (and sound speed for later sonar use).

Sources: a constant, a depth -> density table (CTD-like), or TEOS-10 from a temperature /
practical-salinity profile through ``gsw`` (the reference TEOS-10 implementation). TEOS-10 is
evaluated once, on a 0.5 m depth grid at load time, so a lookup is a binary search plus a linear
interpolation (< 1 us) instead of a gsw call per integrator step. Below the profile, T and S
are held and density still follows pressure; above it, the first row is held.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal, Optional

import numpy as np

from .. import config as _config
from ..config import check
from ..errors import InputError
from .profiles import DepthTable, csv_table_rows, read_depth_value_csv


@dataclass
class WaterConfig:
    """``water:`` section. ``type: constant`` (density_kg_m3), ``profile`` (depth_m +
    density_kg_m3 lists, or file with header ``depth_m,density_kg_m3``) or ``teos10``
    (depth_m + temperature_c + salinity_psu lists, or file with header
    ``depth_m,temperature_c,salinity_psu``; in-situ temperature, practical salinity)."""
    type: Literal["constant", "profile", "teos10"] = "constant"
    density_kg_m3: float | list[float] = 1025.0
    sound_speed_m_s: float = field(default=1500.0, metadata=check(gt=0))
    file: Optional[Path] = None
    depth_m: Optional[list[float]] = None
    temperature_c: Optional[list[float]] = None
    salinity_psu: Optional[list[float]] = None
    latitude_deg: Optional[float] = field(default=None, metadata=check(min=-90, max=90))
    longitude_deg: Optional[float] = field(default=None, metadata=check(min=-180, max=360))
    max_depth_m: float = field(default=1200.0, metadata=check(gt=0))

    def validate(self):
        if self.type == "constant":
            if not isinstance(self.density_kg_m3, float) or not 900 < self.density_kg_m3 < 1100:
                raise InputError("a constant density must be a number in (900, 1100) kg/m3",
                                 field="density_kg_m3")
        elif self.type == "profile":
            if (self.file is None) == (self.depth_m is None):
                raise InputError("give file or depth_m/density_kg_m3 lists", field="file")
            if self.depth_m is not None and (not isinstance(self.density_kg_m3, list)
                                             or len(self.density_kg_m3) != len(self.depth_m)):
                raise InputError("density_kg_m3 needs one value per depth_m",
                                 field="density_kg_m3")
        else:
            if (self.file is None) == (self.depth_m is None):
                raise InputError("give file or depth_m/temperature_c/salinity_psu lists",
                                 field="file")
            if self.depth_m is not None and not (
                    self.temperature_c and self.salinity_psu
                    and len(self.temperature_c) == len(self.salinity_psu) == len(self.depth_m)):
                raise InputError("temperature_c and salinity_psu need one value per depth_m",
                                 field="temperature_c")


class ConstantWater:
    def __init__(self, rho=1025.0, c=1500.0):
        self.rho, self.c = float(rho), float(c)

    def density(self, t, n, e, d):
        return self.rho

    def sound_speed(self, t, n, e, d):
        return self.c


class ProfileWater:
    """Density from a depth table (linear, held beyond the ends)."""

    def __init__(self, table: DepthTable, c=1500.0, sound: DepthTable | None = None):
        for v in table.v:
            if not 900.0 < v < 1100.0:
                raise InputError(f"density {v} kg/m3 is not sea or fresh water", file=table.source)
        self.table, self.c, self.sound = table, float(c), sound

    def density(self, t, n, e, d):
        return self.table(d)

    def sound_speed(self, t, n, e, d):
        return self.sound(d) if self.sound is not None else self.c


def teos10_water(depth_m, temperature_c, salinity_psu, lat, lon, *, max_depth_m=1200.0,
                 step_m=0.5, source=None) -> ProfileWater:
    """In-situ density and sound speed (TEOS-10, gsw) tabulated on a fine depth grid."""
    import gsw
    d = np.asarray(depth_m, float)
    if np.any(np.diff(d) <= 0):
        k = int(np.argmax(np.diff(d) <= 0)) + 1
        raise InputError(f"depths must increase (row {k + 1}: {d[k]} after {d[k - 1]})",
                         file=source)
    T = np.asarray(temperature_c, float)
    SP = np.asarray(salinity_psu, float)
    if np.any(~np.isfinite(T)) or np.any(~np.isfinite(SP)) or np.any(SP < 0) or np.any(SP > 42):
        raise InputError("temperature/salinity must be finite, 0 <= S <= 42", file=source)
    grid = np.arange(0.0, max(max_depth_m, d[-1]) + step_m, step_m)
    Tg = np.interp(grid, d, T)
    Sg = np.interp(grid, d, SP)
    p = gsw.p_from_z(-grid, lat)
    SA = gsw.SA_from_SP(Sg, p, lon, lat)
    CT = gsw.CT_from_t(SA, Tg, p)
    rho = gsw.rho(SA, CT, p)
    c = gsw.sound_speed(SA, CT, p)
    return ProfileWater(DepthTable(grid.tolist(), rho.tolist(), source=source, name="density"),
                        sound=DepthTable(grid.tolist(), c.tolist(), source=source,
                                         name="sound speed"))


def _read_ts_csv(path):
    f = str(path)
    rows = []
    for ln, cells in csv_table_rows(path, ("depth_m", "temperature_c", "salinity_psu")):
        try:
            vals = [float(c) for c in cells]
        except ValueError:
            raise InputError("not a number", file=f, line=ln) from None
        if not all(math.isfinite(v) for v in vals):
            raise InputError("non-finite value", file=f, line=ln)
        if rows and not vals[0] > rows[-1][0]:
            raise InputError(f"non-monotonic depth {vals[0]} m after {rows[-1][0]} m", file=f,
                             line=ln)
        rows.append(vals)
    if not rows:
        raise InputError("no data rows", file=f)
    a = np.array(rows)
    return a[:, 0], a[:, 1], a[:, 2], f


def make_water_properties(cfg: WaterConfig, frame=None):
    """-> object with ``density(t, n, e, d)`` (kg/m3) and ``sound_speed(t, n, e, d)`` (m/s)."""
    if cfg.type == "constant":
        return ConstantWater(cfg.density_kg_m3, cfg.sound_speed_m_s)
    if cfg.type == "profile":
        if cfg.file is not None:
            tab = read_depth_value_csv(cfg.file, "density_kg_m3")
        else:
            tab = DepthTable(cfg.depth_m, cfg.density_kg_m3, name="density")
        return ProfileWater(tab, cfg.sound_speed_m_s)
    lat = cfg.latitude_deg if cfg.latitude_deg is not None else (frame.lat0_deg if frame else None)
    lon = cfg.longitude_deg if cfg.longitude_deg is not None else (frame.lon0_deg if frame else None)
    if lat is None or lon is None:
        raise InputError("teos10 needs latitude_deg/longitude_deg or the mission frame",
                         field="latitude_deg")
    if cfg.file is not None:
        d, T, S, src = _read_ts_csv(cfg.file)
    else:
        d, T, S, src = cfg.depth_m, cfg.temperature_c, cfg.salinity_psu, None
    return teos10_water(d, T, S, lat, lon, max_depth_m=cfg.max_depth_m, source=src)


def load_water_config(path, section: str | None = None) -> WaterConfig:
    cfg = _config.load(WaterConfig, path, section=section)
    if cfg.file is not None and not cfg.file.is_absolute():
        cfg.file = Path(path).parent / cfg.file
    return cfg


__all__ = ["WaterConfig", "make_water_properties", "load_water_config", "ConstantWater",
           "ProfileWater", "teos10_water"]
