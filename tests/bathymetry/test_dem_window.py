"""Large DEMs: only the window around the mission is read and projected."""

import math

import numpy as np
import pytest
from scipy.io import netcdf_file

from augdrake.environment.dem import (MAX_RADIUS_M, DemConfig, load_dem, mission_window,
                                      read_source)
from augdrake.errors import InputError
from augdrake.geo import LocalFrame

FRAME = LocalFrame(41.5, -70.5)
POINTS = [(0.0, 0.0), (8_000.0, -5_000.0), (-3_000.0, 12_000.0)]     # starts and waypoints


def depth_fn(lat, lon):
    return 1500.0 + 300.0 * np.sin(np.radians(lat) * 40.0) * np.cos(np.radians(lon) * 30.0)


def regional_nc(path, *, x_first=False, netcdf4=False, half_deg=3.0, step=0.004):
    """A 6 x 6 degree geographic grid (~660 x 500 km): too large to project whole."""
    lat = 41.5 + np.arange(-half_deg, half_deg + step / 2, step)
    lon = -70.5 + np.arange(-half_deg, half_deg + step / 2, step)
    LAT, LON = np.meshgrid(lat, lon, indexing="ij")
    z = -depth_fn(LAT, LON).astype(np.float32)          # elevation, positive up
    if x_first:
        z = z.T
    dims = ("lon", "lat") if x_first else ("lat", "lon")
    if netcdf4:
        import netCDF4
        with netCDF4.Dataset(str(path), "w") as f:
            f.createDimension("lat", len(lat))
            f.createDimension("lon", len(lon))
            f.createVariable("lat", "f8", ("lat",))[:] = lat
            f.createVariable("lon", "f8", ("lon",))[:] = lon
            f.createVariable("elevation", "f4", dims)[:] = z
    else:
        with netcdf_file(str(path), "w") as f:
            f.createDimension("lat", len(lat))
            f.createDimension("lon", len(lon))
            f.createVariable("lat", "d", ("lat",))[:] = lat
            f.createVariable("lon", "d", ("lon",))[:] = lon
            f.createVariable("elevation", "f", dims)[:] = z
    return lat, lon


@pytest.mark.parametrize("x_first, netcdf4", [(False, False), (True, False), (False, True)])
def test_only_the_mission_window_is_read(tmp_path, x_first, netcdf4):
    lat, lon = regional_nc(tmp_path / "region.nc", x_first=x_first, netcdf4=netcdf4)
    cfg = DemConfig(file=tmp_path / "region.nc", resolution_m=200.0, window_margin_m=20_000.0)
    # Whole, it reaches ~400 km from the origin: the local tangent plane would distort it.
    with pytest.raises(InputError, match="km from the mission origin"):
        load_dem(cfg, FRAME)
    win = mission_window(FRAME, POINTS, cfg.window_margin_m, True)
    src = read_source(cfg, lambda geographic, crs: win)
    assert src.depth.shape[0] < 0.2 * len(lat) and src.depth.shape[1] < 0.2 * len(lon)
    # the window plus one node of padding on every side, nothing more
    assert src.y[0] <= win.y_lo and src.y[1] > win.y_lo
    assert src.y[-1] >= win.y_hi and src.y[-2] < win.y_hi
    assert src.x[0] <= win.x_lo and src.x[1] > win.x_lo
    dem = load_dem(cfg, FRAME, POINTS)
    # The local grid spans the points' bounding box plus the margin (to a source cell).
    assert dem.north0 <= -3_000.0 - 20_000.0 + 500.0 and dem.north_max >= 8_000.0 + 19_500.0
    assert dem.east0 <= -5_000.0 - 20_000.0 + 500.0 and dem.east_max >= 12_000.0 + 19_500.0
    assert dem.north_max - dem.north0 < 31_000.0 + 20_000.0 * 2 + 1_000.0
    rng = np.random.default_rng(4)
    n = rng.uniform(dem.north0 + 500, dem.north_max - 500, 300)
    e = rng.uniform(dem.east0 + 500, dem.east_max - 500, 300)
    la, lo = FRAME.to_latlon(n, e)
    # 200 m local cells over ~450 m source cells of a smooth field: interpolation error only
    np.testing.assert_allclose(dem.depth_at(n, e), depth_fn(la, lo), atol=2.0)


def test_window_values_equal_the_whole_read(tmp_path):
    regional_nc(tmp_path / "small.nc", half_deg=0.5, step=0.01)
    cfg = DemConfig(file=tmp_path / "small.nc")
    whole = read_source(cfg)
    win = mission_window(FRAME, POINTS, 5_000.0, True)
    part = read_source(cfg, lambda g, c: win)
    i0 = int(np.searchsorted(whole.y, part.y[0]))
    j0 = int(np.searchsorted(whole.x, part.x[0]))
    h, w = part.depth.shape
    np.testing.assert_array_equal(part.depth, whole.depth[i0:i0 + h, j0:j0 + w])
    np.testing.assert_array_equal(part.y, whole.y[i0:i0 + h])
    np.testing.assert_array_equal(part.x, whole.x[j0:j0 + w])


def test_geotiff_window_in_utm(tmp_path):
    rasterio = pytest.importorskip(
        "rasterio", reason="GeoTIFF DEMs need the geotiff extra (pip install -e '.[geotiff]'); "
        "CI installs the ci extra, which has it")
    from pyproj import Transformer
    from rasterio.transform import from_origin
    crs = "EPSG:32619"
    to_utm = Transformer.from_crs("EPSG:4326", crs, always_xy=True)
    x0, y0 = to_utm.transform(-70.9, 41.8)
    W, H, res = 1600, 1400, 50.0                         # 80 x 70 km
    xs = x0 + res * (np.arange(W) + 0.5)
    ys = y0 - res * (np.arange(H) + 0.5)
    X, Y = np.meshgrid(xs, ys)
    elev = (-(40.0 + 0.001 * (X - x0) + 0.0005 * (y0 - Y))).astype(np.float32)
    with rasterio.open(tmp_path / "dem.tif", "w", driver="GTiff", width=W, height=H, count=1,
                       dtype="float32", crs=crs, transform=from_origin(x0, y0, res, res)) as ds:
        ds.write(elev, 1)
    cfg = DemConfig(file=tmp_path / "dem.tif", resolution_m=50.0, window_margin_m=3_000.0)
    frame = LocalFrame(41.55, -70.6)
    pts = [(0.0, 0.0), (2_000.0, 1_000.0)]
    win = mission_window(frame, pts, cfg.window_margin_m, False, crs)
    part = read_source(cfg, lambda g, c: win)
    assert part.depth.shape[0] < 0.2 * H and part.depth.shape[1] < 0.2 * W
    whole = read_source(cfg)
    i0 = int(np.searchsorted(whole.y, part.y[0]))
    j0 = int(np.searchsorted(whole.x, part.x[0]))
    h, w = part.depth.shape
    np.testing.assert_array_equal(part.depth, whole.depth[i0:i0 + h, j0:j0 + w])
    dem = load_dem(cfg, frame, pts)
    # (+ the UTM grid convergence, ~1 deg here, widens the bounding box a little)
    assert dem.north_max - dem.north0 < 2_000.0 + 2 * 3_000.0 + 600.0
    n = np.array([0.0, 1_500.0, -2_000.0])
    e = np.array([0.0, 3_000.0, -1_000.0])
    lat, lon = frame.to_latlon(n, e)
    ux, uy = to_utm.transform(lon, lat)
    np.testing.assert_allclose(dem.depth_at(n, e),
                               40.0 + 0.001 * (ux - x0) + 0.0005 * (y0 - uy), atol=0.01)


def test_mission_off_the_dem_is_a_clear_error(tmp_path):
    regional_nc(tmp_path / "small.nc", half_deg=0.2, step=0.01)
    cfg = DemConfig(file=tmp_path / "small.nc", window_margin_m=1_000.0)
    with pytest.raises(InputError, match="does not cover the mission area") as e:
        load_dem(cfg, FRAME, [(90_000.0, 90_000.0)])
    assert "small.nc" in str(e.value)


def test_window_is_clipped_to_the_tangent_plane_limit():
    win = mission_window(FRAME, [(0.0, 0.0)], 10 * MAX_RADIUS_M, True)
    lat_span_km = (win.y_hi - win.y_lo) * 111.32
    assert lat_span_km == pytest.approx(2 * MAX_RADIUS_M / 1000.0, rel=0.02)
    lon_span_km = (win.x_hi - win.x_lo) * 111.32 * math.cos(math.radians(41.5))
    assert lon_span_km == pytest.approx(2 * MAX_RADIUS_M / 1000.0, rel=0.05)
