"""DEM readers, NoData handling and projection into the local frame."""

import math
import warnings

import numpy as np
import pytest
from scipy.io import netcdf_file

from augdrake.environment.dem import (
    DEFAULT_ORIGIN, DemConfig, LocalDem, check_coverage, fill_small_holes, load_dem, mask_nodata,
    read_netcdf, read_source, seafloor_depth)
from augdrake.environment.tiles import mesh_arrays
from augdrake.errors import InputError
from augdrake.geo import LocalFrame

FRAME = LocalFrame(*DEFAULT_ORIGIN)


@pytest.fixture(scope="module")
def woods_hole():
    return load_dem(DemConfig(), FRAME)


def _write_nc(path, lat, lon, z, *, name="elevation", fill=None, positive=None):
    with netcdf_file(str(path), "w") as f:
        f.createDimension("lat", len(lat))
        f.createDimension("lon", len(lon))
        v = f.createVariable("lat", "d", ("lat",))
        v[:] = lat
        v = f.createVariable("lon", "d", ("lon",))
        v[:] = lon
        v = f.createVariable(name, "f", ("lat", "lon"))
        v[:] = z
        if fill is not None:
            v._FillValue = np.float32(fill)
        if positive is not None:
            v.positive = positive


def test_shipped_woods_hole_matches_its_readme(woods_hole, shared_data):
    # README: elevation -28.4 .. +36.7 m (positive up) -> depth -36.7 .. 28.4 m (positive down)
    src = read_source(DemConfig())
    assert np.nanmax(src.depth) == pytest.approx(28.4, abs=0.1)
    assert np.nanmin(src.depth) == pytest.approx(-36.7, abs=0.1)
    assert np.isnan(src.depth).mean() == pytest.approx(0.043, abs=0.005)
    # The packaged copy is the shared file byte for byte.
    shared = read_netcdf(shared_data / "bathymetry" / "woods_hole_buzzbay_9m.nc")
    assert shared.checksum == src.checksum
    # True metres: 0.05 deg of longitude at 41.53 N is 4166 m (not 5566 m of Web-Mercator).
    width = woods_hole.east_max - woods_hole.east0
    assert width == pytest.approx(0.05 * 111_320 * math.cos(math.radians(41.53)), rel=0.01)
    assert woods_hole.res == pytest.approx(9.26, abs=0.05)


def test_local_grid_reproduces_source_at_geodetic_points(woods_hole):
    """A node of the local grid carries the source value at its own lat/lon (bilinear)."""
    from scipy.interpolate import RegularGridInterpolator
    src = read_source(DemConfig())
    f = RegularGridInterpolator((src.y, src.x), src.depth)
    rng = np.random.default_rng(3)
    n = rng.uniform(-3000, 3000, 200)
    e = rng.uniform(-1900, 1900, 200)
    lat, lon = FRAME.to_latlon(n, e)
    ref = f(np.column_stack([lat, lon]))
    got = seafloor_depth(n, e, woods_hole)
    ok = np.isfinite(ref) & np.isfinite(got)
    assert ok.sum() > 150
    # Two bilinear interpolations in a row differ by a fraction of the local relief per cell.
    assert np.median(np.abs(got[ok] - ref[ok])) < 0.05
    assert np.max(np.abs(got[ok] - ref[ok])) < 1.0
    # Default-argument form is the same DEM.
    assert seafloor_depth(n[:5], e[:5]) == pytest.approx(got[:5], nan_ok=True)


def test_nodata_sentinels_masked_and_small_holes_filled(tmp_path):
    lat = 41.5 + np.arange(40) / 1000.0
    lon = -70.7 + np.arange(50) / 1000.0
    LON, LAT = np.meshgrid(lon, lat)
    z = -(20.0 + 1000.0 * (LON + 70.7)).astype(np.float32)      # elevation, 20..69 m deep
    z[10, 10] = -9999.0              # 1-cell hole -> filled
    z[20, 20:22] = 3.4e38            # 2-cell spike -> filled
    z[30:36, 30:36] = -32768.0       # 36 cells -> unknown bottom
    p = tmp_path / "holes.nc"
    _write_nc(p, lat, lon, z, fill=-9999.0)
    src = read_netcdf(p)
    assert np.isnan(src.depth).sum() == 1 + 2 + 36
    filled = fill_small_holes(src.depth, 4)
    assert np.isnan(filled).sum() == 36
    # IDW of a linear field is exact to the field's variation over the stencil.
    assert filled[10, 10] == pytest.approx(20.0 + 1000.0 * (lon[10] + 70.7), abs=0.5)
    dem = load_dem(DemConfig(file=p, resolution_m=20.0), LocalFrame(41.52, -70.675))
    assert np.nanmax(np.abs(dem.depth)) < 100
    verts, nrm, tris = mesh_arrays(dem)
    assert np.all(np.isfinite(verts)) and np.all(np.abs(verts[:, 2]) < 100)
    assert np.all(np.isfinite(nrm))


def test_mask_nodata_forms():
    z = np.array([1.0, np.nan, -9999.0, 3.4e38, -3.6e38, 32767.0, 5.0, 7.25])
    m = mask_nodata(z, nodata=7.25)
    assert np.isnan(m).tolist() == [False, True, True, True, True, True, False, True]


def test_depth_variable_sign_and_xyz_npz_readers_agree(tmp_path):
    lat = 41.5 + np.arange(30) / 1000.0
    lon = -70.7 + np.arange(30) / 1000.0
    LON, LAT = np.meshgrid(lon, lat)
    depth = 30.0 + 500.0 * (LAT - 41.5)            # positive down, 30..44.5 m
    _write_nc(tmp_path / "d.nc", lat, lon, depth, name="depth")
    a = read_netcdf(tmp_path / "d.nc")
    assert np.allclose(a.depth, depth, atol=1e-4)
    with open(tmp_path / "g.xyz", "w") as f:
        for i in reversed(range(30)):   # any row order
            for j in range(30):
                f.write(f"{lon[j]:.6f} {lat[i]:.6f} {-depth[i, j]:.4f}\n")
    cfg = DemConfig(file=tmp_path / "g.xyz", z_positive="up")
    b = read_source(cfg)
    assert np.allclose(b.depth, depth, atol=1e-3)
    np.savez(tmp_path / "g.npz", lon=lon, lat=lat, elevation=-depth)
    c = read_source(DemConfig(file=tmp_path / "g.npz"))
    assert np.allclose(c.depth, depth)


def test_geotiff_projected_utm_plane(tmp_path):
    rasterio = pytest.importorskip(
        "rasterio", reason="GeoTIFF DEMs need the geotiff extra (pip install -e '.[geotiff]'); "
        "CI installs the ci extra, which has it")
    from pyproj import Transformer
    from rasterio.transform import from_origin
    crs = "EPSG:32619"                                   # UTM 19N covers 70.7 W
    to_utm = Transformer.from_crs("EPSG:4326", crs, always_xy=True)
    x0, y0 = to_utm.transform(-70.7, 41.54)
    W, H, res = 200, 150, 10.0
    xs = x0 + res * (np.arange(W) + 0.5)
    ys = y0 - res * (np.arange(H) + 0.5)
    X, Y = np.meshgrid(xs, ys)
    elev = (-(40.0 + 0.01 * (X - x0))).astype(np.float32)   # deeper to the east (UTM x)
    elev[5, 5] = -32768
    with rasterio.open(tmp_path / "dem.tif", "w", driver="GTiff", width=W, height=H, count=1,
                       dtype="float32", crs=crs, transform=from_origin(x0, y0, res, res),
                       nodata=-32768) as ds:
        ds.write(elev, 1)
    frame = LocalFrame(41.53, -70.69)
    dem = load_dem(DemConfig(file=tmp_path / "dem.tif"), frame)
    # Check against the analytic plane at random local points through the real projection.
    rng = np.random.default_rng(1)
    n = rng.uniform(dem.north0 + 50, dem.north_max - 50, 100)
    e = rng.uniform(dem.east0 + 50, dem.east_max - 50, 100)
    lat, lon = frame.to_latlon(n, e)
    ux, uy = to_utm.transform(lon, lat)
    ref = 40.0 + 0.01 * (ux - x0)
    got = dem.depth_at(n, e)
    ok = np.isfinite(got)
    assert ok.mean() > 0.9
    assert np.max(np.abs(got[ok] - ref[ok])) < 0.01


def test_bad_files_fail_before_the_run(tmp_path):
    lat = 41.5 + np.arange(20) / 1000.0
    lon = -70.7 + np.arange(20) / 1000.0
    good = tmp_path / "good.nc"
    _write_nc(good, lat, lon, -np.full((20, 20), 10.0))
    trunc = tmp_path / "trunc.nc"
    trunc.write_bytes(good.read_bytes()[:300])
    with pytest.raises(InputError, match="corrupt"):
        read_netcdf(trunc)
    (tmp_path / "junk.nc").write_bytes(b"hello world, not a netcdf")
    with pytest.raises(InputError, match="not a NetCDF"):
        read_netcdf(tmp_path / "junk.nc")
    empty = tmp_path / "empty.nc"
    _write_nc(empty, lat, lon, np.full((20, 20), np.nan))
    with pytest.raises(InputError, match="no valid data"):
        read_netcdf(empty)
    with pytest.raises(InputError, match="not found"):
        read_source(DemConfig(file=tmp_path / "missing.nc"))
    (tmp_path / "bad.xyz").write_text("1 2 3\n1 2\n")
    with pytest.raises(InputError) as ei:
        read_source(DemConfig(file=tmp_path / "bad.xyz", z_positive="up"))
    assert ei.value.line == 2
    # A DEM far from the mission frame.
    with pytest.raises(InputError, match="km from the mission origin"):
        load_dem(DemConfig(file=good), LocalFrame(10.0, 20.0))


def test_coverage_error_and_flat_fallback(woods_hole):
    cfg = DemConfig()
    check_coverage(woods_hole, [(0, 0), (1000, -500)], cfg, margin_m=100)
    with pytest.raises(InputError, match="does not cover"):
        check_coverage(woods_hole, [(0, 0), (9000, 0)], cfg)
    with warnings.catch_warnings(record=True) as w:
        warnings.simplefilter("always")
        flat = check_coverage(woods_hole, [(9000, 0)], DemConfig(fallback_depth_m=42.0))
    assert any("flat bottom" in str(x.message) for x in w)
    assert flat.depth_at(9000, 0) == 42.0


def test_grid_raycast_on_a_plane():
    res = 5.0
    n = np.arange(0, 1001, res)
    N, E = np.meshgrid(n, n, indexing="ij")
    dem = LocalDem(0.0, 0.0, res, 40.0 + 0.2 * E)   # slope 0.2 rising to the west
    o = np.array([500.0, 500.0, 10.0])
    dirs = np.array([[0, 0, 1], [0, math.sin(0.5), math.cos(0.5)], [0, -math.sin(0.5), math.cos(0.5)]])
    r = dem.raycast(o, dirs, 300.0)
    # plane: depth = 140 + 0.2 (e - 500); ray: d = 10 + t c, e = 500 + t s
    s, c = dirs[:, 1], dirs[:, 2]
    ref = 130.0 / (c - 0.2 * s)
    assert r == pytest.approx(ref, abs=1e-6)
    assert np.isnan(dem.raycast(o, [[0, 0, -1]], 300.0)).all()       # looking up
    assert np.isnan(dem.raycast(o, [[0, 0, 1]], 100.0)).all()        # beyond max range


def _woods_hole_scaled(tmp_path, scale, units=None):
    """The shipped Woods Hole grid with its elevations times ``scale`` (and a units label)."""
    from augdrake.environment.dem import default_dem_path
    with netcdf_file(str(default_dem_path()), "r", mmap=False) as f:
        lat, lon = f.variables["lat"][:].copy(), f.variables["lon"][:].copy()
        z = f.variables["elevation"][:].copy()
    p = tmp_path / f"wh_{scale:g}.nc"
    _write_nc(p, lat, lon, z * scale, positive="up")
    if units is not None:
        with netcdf_file(str(p), "a") as f:
            f.variables["elevation"].units = units
    return p


def test_dem_units_attribute_converts_and_cm_without_it_is_suspicious(tmp_path, woods_hole):
    n, e = 0.0, 0.0
    ref = float(woods_hole.depth_at(n, e))
    cm = load_dem(DemConfig(file=_woods_hole_scaled(tmp_path, 100.0, "cm")), FRAME)
    assert float(cm.depth_at(n, e)) == pytest.approx(ref, rel=1e-5)
    ft = load_dem(DemConfig(file=_woods_hole_scaled(tmp_path, 1 / 0.3048, "ft")), FRAME)
    assert float(ft.depth_at(n, e)) == pytest.approx(ref, rel=1e-5)
    with pytest.warns(UserWarning, match=r"median seafloor slope \d+ deg: depths in cm"):
        load_dem(DemConfig(file=_woods_hole_scaled(tmp_path, 100.0)), FRAME)
    with warnings.catch_warnings():
        warnings.simplefilter("error")           # the real grid is not suspicious
        load_dem(DemConfig(), FRAME)
    with pytest.raises(InputError, match="has units 'k', not a length"):
        load_dem(DemConfig(file=_woods_hole_scaled(tmp_path, 1.0, "K")), FRAME)
    deep = tmp_path / "deep.nc"
    _write_nc(deep, 41.5 + np.arange(20) / 1000.0, -70.7 + np.arange(20) / 1000.0,
              -np.full((20, 20), 4000.0) * 100.0)     # a 4 km ocean in cm
    with pytest.raises(InputError, match=r"no valid data .*a DEM in cm or dm\?"):
        read_netcdf(deep)


def test_a_start_on_land_names_the_flipped_sign(tmp_path):
    """The shipped Woods Hole grid with its sign flipped: the default mission's start (11 m of
    water) reads as 11 m of land."""
    import shutil
    from augdrake.diagrams.mission import build_mission_diagram
    from augdrake.scenario import MISSIONS_DIR, load_scenario
    shutil.copytree(MISSIONS_DIR / "buzzards_bay", tmp_path / "buzzards_bay")
    flipped = _woods_hole_scaled(tmp_path, -1.0)
    text = (MISSIONS_DIR / "default.yaml").read_text().replace(
        "  bathymetry: {}", f"  bathymetry: {{file: {flipped}}}")
    p = tmp_path / "flipped.yaml"
    p.write_text(text)
    with pytest.raises(InputError, match=r"the start of glider1 is on land \(\d+\.\d m above "
                                         r"the sea surface .*is the DEM's sign flipped") as e:
        build_mission_diagram(load_scenario(p))
    line = next(i for i, s in enumerate(text.splitlines(), 1) if s.strip().startswith("start:"))
    assert (e.value.file, e.value.line, e.value.field) == (str(p), line, "vehicles[0].start")


def test_depth_at_point_is_depth_at_bit_for_bit(woods_hole):
    """The scalar query (a vehicle's bottom every 4 s) gives depth_at's bits: inside, on the
    grid's edges and corners, over unknown bottom (the Woods Hole grid's land is NaN) and off
    the grid."""
    dem = woods_hole
    rng = np.random.default_rng(3)
    n = rng.uniform(dem.north0 - 200.0, dem.north_max + 200.0, 20_000)
    e = rng.uniform(dem.east0 - 200.0, dem.east_max + 200.0, 20_000)
    edges_n = [dem.north0, dem.north_max, dem.north0, dem.north_max, dem.north0 + 3 * dem.res]
    edges_e = [dem.east0, dem.east_max, dem.east_max, dem.east0, dem.east0 + 0.5 * dem.res]
    n, e = np.concatenate([n, edges_n]), np.concatenate([e, edges_e])
    ref = dem.depth_at(n, e)
    got = np.array([dem.depth_at_point(float(a), float(b)) for a, b in zip(n, e)])
    assert np.isnan(ref).any() and np.isfinite(ref).sum() > 10_000
    np.testing.assert_array_equal(got, ref)              # NaN where ref is NaN, else equal bits
    assert math.isnan(dem.depth_at_point(dem.north_max + 1e-6, dem.east0))
