"""Write the synthetic shelf DEM of benchmarks (f) and (g): benchmarks/scenarios/shelf/shelf_dem.nc.

A gently sloping continental shelf, 35 m deep at its north-west corner and 45 m at its
south-east one (about 0.25 m per km), with seeded roughness (Gaussian-filtered white noise,
~1 km features, 0.6 m rms, and a 0.15 m rms 200 m texture), on a 24 x 24 km lat/lon grid of
~100 m spacing centred on the scenario origin. Invented, not a survey: it only gives the
altimeter a bottom that changes under the glider the way a shelf's does.

NetCDF3 classic (scipy writes it, augdrake's DEM reader reads it through scipy), ``elevation``
in metres, positive up, float32; ~0.24 MB. Deterministic: the same numpy gives the same file
(the noise is numpy's PCG64 from SEED).

    python benchmarks/make_shelf_dem.py [OUT]
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np

ORIGIN = (41.05, -70.55)        # lat, lon: the scenarios' origin, south of Martha's Vineyard
HALF_SIZE_M = 12_000.0
SPACING_M = 100.0
DEPTH_NW_M, DEPTH_SE_M = 35.0, 45.0
SEED = 40
OUT = Path(__file__).resolve().parent / "scenarios" / "shelf" / "shelf_dem.nc"


def shelf_depth(north_m: np.ndarray, east_m: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """Depth (m, + down) on the grid of ``north_m`` x ``east_m`` (1-D axes, ascending)."""
    from scipy import ndimage
    # the slope: along the NW -> SE diagonal, DEPTH_NW at one corner, DEPTH_SE at the other
    N, E = np.meshgrid(north_m, east_m, indexing="ij")
    s = (E - N) / (2.0 * HALF_SIZE_M)                      # -1 at NW, +1 at SE
    depth = 0.5 * (DEPTH_NW_M + DEPTH_SE_M) + 0.5 * (DEPTH_SE_M - DEPTH_NW_M) * s
    for sigma_cells, rms in ((10.0, 0.6), (2.0, 0.15)):    # ~1 km swells, ~200 m texture
        z = ndimage.gaussian_filter(rng.standard_normal(depth.shape), sigma_cells, mode="wrap")
        depth += rms * z / z.std()
    return depth


def write(out: Path = OUT) -> Path:
    from scipy.io import netcdf_file
    lat0, lon0 = ORIGIN
    dlat = SPACING_M / 111_320.0
    dlon = SPACING_M / (111_320.0 * math.cos(math.radians(lat0)))
    n = int(round(2 * HALF_SIZE_M / SPACING_M)) + 1
    k = np.arange(n) - (n - 1) / 2
    lat, lon = lat0 + k * dlat, lon0 + k * dlon
    depth = shelf_depth(k * SPACING_M, k * SPACING_M, np.random.default_rng(SEED))
    out.parent.mkdir(parents=True, exist_ok=True)
    f = netcdf_file(str(out), "w", version=1)
    f.title = "augdrake synthetic shelf (benchmarks/make_shelf_dem.py); not for navigation"
    f.createDimension("lat", n)
    f.createDimension("lon", n)
    for name, values, units in (("lat", lat, "degrees_north"), ("lon", lon, "degrees_east")):
        v = f.createVariable(name, "d", (name,))
        v[:] = values
        v.units = units
    z = f.createVariable("elevation", "f", ("lat", "lon"))
    z[:] = (-depth).astype(np.float32)
    z.units, z.positive = "m", "up"
    f.close()
    return out


if __name__ == "__main__":
    print(write(Path(sys.argv[1]) if len(sys.argv) > 1 else OUT))
