"""Gridded ocean-model currents: synthetic ROMS/CROCO/z-level files with analytic fields (every
clone), and the real ROMS (Arctic20) and CROCO files (GPL, from the shared data folder)."""
import math
import warnings

import numpy as np
import pytest
import xarray as xr

from augdrake.environment import tidal as T
from augdrake.environment.gridded import GriddedCurrent
from augdrake.errors import InputError
from augdrake.geo import LocalFrame

FRAME = LocalFrame(41.50, -70.70)
EPOCH = T.parse_utc("2020-05-01T00:00:00Z")
ANG = math.radians(30.0)
NX, NY, DX = 9, 8, 1000.0


def field(t, n, e, depth):
    """Analytic current, linear in each variable so 4-D linear interpolation is exact."""
    return (0.1 + 2e-5 * n - 1e-5 * e + 1e-3 * depth + 1e-6 * t,   # north
            -0.2 + 1e-5 * n + 3e-5 * e - 2e-3 * depth + 2e-6 * t)  # east


def _grid(stagger=""):
    j, i = np.mgrid[0:NY, 0:NX].astype(float)
    if stagger == "u":
        i = i[:, :-1] + 0.5
        j = j[:, :-1]
    elif stagger == "v":
        j = j[:-1, :] + 0.5
        i = i[:-1, :]
    e = (i * math.cos(ANG) - j * math.sin(ANG)) * DX - 3000.0
    n = (i * math.sin(ANG) + j * math.cos(ANG)) * DX - 2000.0
    return n, e


def _latlon(n, e):
    lat, lon = FRAME.to_latlon(n, e)
    return np.asarray(lat), np.asarray(lon)


def write_roms(path, h=120.0, mask_land=None):
    s = np.array([-0.9, -0.7, -0.5, -0.3, -0.1])
    Cs = np.array([-0.85, -0.6, -0.4, -0.22, -0.07])
    hc, times = 20.0, np.array([0.0, 7200.0])
    zeta = np.array([0.0, 0.5])
    def depths(zt):
        z0 = (hc * s + h * Cs) / (hc + h)
        return zt - (zt + (zt + h) * z0)
    u = np.zeros((2, len(s), NY, NX - 1))
    v = np.zeros((2, len(s), NY - 1, NX))
    nu, eu = _grid("u")
    nv, ev = _grid("v")
    for k, t in enumerate(times):
        for l, d in enumerate(depths(zeta[k])):
            fn, fe = field(t, nu, eu, d)
            u[k, l] = fe * math.cos(ANG) + fn * math.sin(ANG)  # along xi
            fn, fe = field(t, nv, ev, d)
            v[k, l] = -fe * math.sin(ANG) + fn * math.cos(ANG)  # along eta
    n, e = _grid()
    lat, lon = _latlon(n, e)
    mask = np.ones((NY, NX))
    if mask_land is not None:
        mask[mask_land] = 0.0
    ds = xr.Dataset(
        {"u": (("ocean_time", "s_rho", "eta_u", "xi_u"), u),
         "v": (("ocean_time", "s_rho", "eta_v", "xi_v"), v),
         "zeta": (("ocean_time", "eta_rho", "xi_rho"), np.broadcast_to(zeta[:, None, None],
                                                                      (2, NY, NX)).copy()),
         "h": (("eta_rho", "xi_rho"), np.full((NY, NX), h)),
         "angle": (("eta_rho", "xi_rho"), np.full((NY, NX), ANG), {"units": "radians"}),
         "mask_rho": (("eta_rho", "xi_rho"), mask),
         "lat_rho": (("eta_rho", "xi_rho"), lat), "lon_rho": (("eta_rho", "xi_rho"), lon),
         "Cs_r": (("s_rho",), Cs), "hc": ((), hc), "Vtransform": ((), 2)},
        coords={"s_rho": ("s_rho", s, {"standard_name": "ocean_s_coordinate_g2"}),
                "ocean_time": ("ocean_time", times,
                               {"units": "seconds since 2020-05-01 00:00:00"})})
    ds.to_netcdf(path)
    return depths


def write_zlevel(path, levels, packed=False):
    n, e = _grid()
    lat, lon = _latlon(n, e)
    times = np.array([0.0, 2.0])  # hours
    ue = np.zeros((2, len(levels), NY, NX))
    vn = np.zeros_like(ue)
    for k, t in enumerate(times * 3600):
        for l, d in enumerate(levels):
            vn[k, l], ue[k, l] = field(t, n, e, d)
    if packed:
        ue[:, -1, 0, 0] = np.nan  # below the seabed in one column -> _FillValue
    ds = xr.Dataset(
        {"water_u": (("time", "depth", "y", "x"), ue,
                     {"standard_name": "eastward_sea_water_velocity"}),
         "water_v": (("time", "depth", "y", "x"), vn,
                     {"standard_name": "northward_sea_water_velocity"}),
         "lat": (("y", "x"), lat, {"standard_name": "latitude"}),
         "lon": (("y", "x"), lon + 360.0, {"standard_name": "longitude"})},  # 0..360 style
        coords={"depth": ("depth", np.asarray(levels, float), {"positive": "down"}),
                "time": ("time", times, {"units": "hours since 2020-05-01"})})
    enc = {}
    if packed:
        pk = {"dtype": "int16", "scale_factor": 2e-5, "add_offset": 0.05, "_FillValue": -32767}
        enc = {"water_u": pk, "water_v": pk}
    ds.to_netcdf(path, encoding=enc)


def _queries(rng, n=200):
    # points inside the rotated grid, away from the boundary rho points (C-grid ghost points,
    # where only one u or v neighbour exists)
    ii = rng.uniform(1.0, NX - 2.0, n)
    jj = rng.uniform(1.0, NY - 2.0, n)
    e = (ii * math.cos(ANG) - jj * math.sin(ANG)) * DX - 3000.0
    nn = (ii * math.sin(ANG) + jj * math.cos(ANG)) * DX - 2000.0
    return nn, e, rng.uniform(0.0, 7200.0, n)


def test_synthetic_roms_rotated_c_grid_is_exact(tmp_path):
    path = tmp_path / "roms.nc"
    depths = write_roms(path)
    g = GriddedCurrent(path, FRAME, EPOCH)
    assert g.grid_relative and g.u_stag and g.v_stag and g.s_coord
    rng = np.random.default_rng(0)
    nn, ee, tt = _queries(rng)
    worst = 0.0
    for n, e, t in zip(nn, ee, tt):
        # inside the level range at both records (levels move with zeta)
        lo, hi = max(depths(0.0)[-1], depths(0.5)[-1]), min(depths(0.0)[0], depths(0.5)[0])
        d = rng.uniform(lo, hi)
        vn, ve, vd = g.velocity_ned(t, n, e, d)
        # between records each column is interpolated at its own levels, linear in depth, so
        # the analytic field comes back exactly
        fn, fe = field(t, n, e, d)
        worst = max(worst, abs(vn - fn), abs(ve - fe))
        assert vd == 0.0
    assert worst < 1e-6


def test_sigma_and_z_versions_give_the_same_profile(tmp_path):
    depths = write_roms(tmp_path / "s.nc")
    write_zlevel(tmp_path / "z.nc", np.sort(depths(0.0)))
    gs = GriddedCurrent(tmp_path / "s.nc", FRAME, EPOCH)
    gz = GriddedCurrent(tmp_path / "z.nc", FRAME, EPOCH)
    assert not gz.grid_relative and not gz.s_coord
    i, j = 4.3, 3.4
    e = (i * math.cos(ANG) - j * math.sin(ANG)) * DX - 3000.0
    n = (i * math.sin(ANG) + j * math.cos(ANG)) * DX - 2000.0
    for d in np.linspace(0.0, 150.0, 31):  # includes held values above / below the levels
        a, b = gs.velocity_ned(0.0, n, e, d), gz.velocity_ned(0.0, n, e, d)
        assert a == pytest.approx(b, abs=1e-9)


def test_packed_int16_is_decoded(tmp_path):
    levels = [0.0, 10.0, 30.0, 60.0]
    write_zlevel(tmp_path / "p.nc", levels, packed=True)
    raw = xr.open_dataset(tmp_path / "p.nc", mask_and_scale=False)
    assert raw["water_u"].dtype == np.int16
    g = GriddedCurrent(tmp_path / "p.nc", FRAME, EPOCH)
    n, e = _grid()
    # at a grid node the value is the decoded one: within half a packing step of the field
    for d in (0.0, 10.0, 45.0):
        vn, ve, _ = g.velocity_ned(3600.0, n[3, 4], e[3, 4], d)
        fn, fe = field(3600.0, n[3, 4], e[3, 4], d)
        assert vn == pytest.approx(fn, abs=1e-5) and ve == pytest.approx(fe, abs=1e-5)
    # corner column (0, 0) has a fill value in its deepest east level: that level is dropped,
    # the level above is held (never the fill value as a current)
    ve_deep = g.velocity_ned(0.0, n[0, 0], e[0, 0], 60.0)[1]
    assert ve_deep == pytest.approx(field(0.0, n[0, 0], e[0, 0], 30.0)[1], abs=1e-5)


def test_land_outside_and_time_errors(tmp_path):
    path = tmp_path / "land.nc"
    land = (slice(0, 3), slice(0, 3))
    write_roms(path, mask_land=land)
    g = GriddedCurrent(path, FRAME, EPOCH)
    n, e = _grid()
    # a cell with one land corner: weights renormalised over the three water columns
    cn, ce = 0.5 * (n[2, 2] + n[3, 3]), 0.5 * (e[2, 2] + e[3, 3])
    vn, ve, _ = g.velocity_ned(0.0, cn, ce, 50.0)
    assert all(math.isfinite(x) for x in (vn, ve))
    ref = np.mean([field(0.0, n[j, i], e[j, i], 50.0) for j, i in ((2, 3), (3, 2), (3, 3))],
                  axis=0)
    assert (vn, ve) == pytest.approx(tuple(ref), abs=2e-3)
    with warnings.catch_warnings(record=True) as w:
        warnings.simplefilter("always")
        out = g.velocity_ned(0.0, 0.5 * (n[0, 0] + n[1, 1]), 0.5 * (e[0, 0] + e[1, 1]), 50.0)
    assert out == (0.0, 0.0, 0.0) and g.land_warnings == 1 and "current set to zero" in str(
        w[0].message)
    with pytest.raises(InputError, match="outside the model grid") as ex:
        g.velocity_ned(0.0, 50_000.0, 0.0, 5.0)
    assert ex.value.file == str(path)
    with pytest.raises(InputError, match="outside the model records"):
        g.velocity_ned(9000.0, cn, ce, 5.0)
    held = GriddedCurrent(path, FRAME, EPOCH, outside="hold")
    assert held.velocity_ned(9000.0, cn, ce, 5.0) == held.velocity_ned(7200.0, cn, ce, 5.0)
    # The records' span, for the check before a run (none when holding the nearest record).
    assert g.time_span_unix() == (EPOCH, EPOCH + 7200.0) and held.time_span_unix() is None
    from augdrake.environment.currents import CurrentField, Layer, Schedule, check_time_coverage
    f = CurrentField([Layer("roms", g, Schedule())])
    check_time_coverage(f, EPOCH, 7200.0)
    with pytest.raises(InputError, match="ends after .* outside: hold") as ex:
        check_time_coverage(f, EPOCH, 9000.0)
    assert str(path) in ex.value.message


def write_croco(tmp_path):
    """The synthetic ROMS field in CROCO's layout: the grid (h, angle, mask, lat/lon) in a
    file of its own, Cs_rho for Cs_r, a ``time`` axis in seconds with no epoch (as in CROCO's
    history files, hence time_origin_utc). Stands in for the real CROCO files, which may not
    be shipped."""
    depths = write_roms(tmp_path / "roms.nc")
    with xr.open_dataset(tmp_path / "roms.nc", decode_times=False) as roms:
        roms = roms.load()
    grid = ["h", "angle", "mask_rho", "lat_rho", "lon_rho"]
    roms[grid].to_netcdf(tmp_path / "croco_grd.nc")
    his = roms.drop_vars(grid).rename({"Cs_r": "Cs_rho", "ocean_time": "time"})
    his["time"].attrs = {"units": "second", "long_name": "time since initialization"}
    his.to_netcdf(tmp_path / "croco_his.nc")
    return tmp_path / "croco_his.nc", tmp_path / "croco_grd.nc", depths


def test_synthetic_croco_grid_file_and_time_origin(tmp_path):
    his, grd, depths = write_croco(tmp_path)
    g = GriddedCurrent(his, FRAME, EPOCH, grid_file=grd, time_origin_utc="2020-05-01T00:00:00Z")
    assert g.vtransform == 2 and g.u_stag and g.v_stag and g.s_coord and g.grid_relative
    rng = np.random.default_rng(1)
    worst = 0.0
    for n, e, t in zip(*_queries(rng, 50)):
        lo, hi = max(depths(0.0)[-1], depths(0.5)[-1]), min(depths(0.0)[0], depths(0.5)[0])
        d = rng.uniform(lo, hi)
        vn, ve, _ = g.velocity_ned(t, n, e, d)
        fn, fe = field(t, n, e, d)
        worst = max(worst, abs(vn - fn), abs(ve - fe))
    assert worst < 1e-6
    with pytest.raises(InputError, match="time_origin_utc"):
        GriddedCurrent(his, FRAME, EPOCH, grid_file=grd)


@pytest.fixture(scope="module")
def arctic(shared_data):
    return shared_data / "ocean_models" / "opendrift" / "Arctic20_1to5Feb_2016.nc"


def test_real_roms_arctic_rotation_and_laziness(arctic):
    raw = xr.open_dataset(arctic, decode_times=False)
    j, i = 25, 45
    lat, lon = float(raw.latitude[j, i]), float(raw.longitude[j, i])
    frame = LocalFrame(lat, lon)
    t0 = float(raw.time[0])
    g = GriddedCurrent(arctic, frame, t0, chunk=16)
    assert g.grid_relative and not g.s_coord
    # polar stereographic, lon_0 = 58: the grid x axis is turned by lon - 58 from east
    a = math.radians(58.0 - lon)
    assert math.atan2(g.sina[j, i], g.cosa[j, i]) == pytest.approx(a, abs=math.radians(0.5))
    u, v = float(raw.u[0, 0, j, i]), float(raw.v[0, 0, j, i])
    vn, ve, _ = g.velocity_ned(0.0, 0.0, 0.0, 0.0)
    ca, sa = g.cosa[j, i], g.sina[j, i]
    assert (vn, ve) == pytest.approx((u * sa + v * ca, u * ca - v * sa), abs=1e-6)
    assert math.hypot(vn, ve) == pytest.approx(math.hypot(u, v), abs=1e-6)
    # halfway between records 0 and 1 at 100 m: the mean of the two records' node values
    vn2 = g.velocity_ned(43200.0, 0.0, 0.0, 100.0)[0]
    ref = [float(raw.u[k, 7, j, i]) * sa + float(raw.v[k, 7, j, i]) * ca for k in (0, 1)]
    assert vn2 == pytest.approx(np.mean(ref), abs=1e-6)
    # below the seabed (328 m here) the deepest valid level is held, never NaN
    deep = g.velocity_ned(0.0, 0.0, 0.0, 2500.0)
    assert all(math.isfinite(x) for x in deep)
    # a day of glider-like drift reads 2 records x 1 tile, not the file
    for k in range(2000):
        g.velocity_ned(k * 40.0, k * 0.5, -k * 0.3, 50.0 + k % 100)
    assert g.reads <= 4
    decoded_mb = 2 * raw.u.size * 8 / 1e6  # u and v of the whole file as float64
    assert g.cached_megabytes() < 0.2 * decoded_mb


def test_real_croco_s_levels(shared_data):
    d = shared_data / "ocean_models" / "opendrift"
    raw = xr.open_dataset(d / "croco_his.nc", decode_times=False)
    j, i = 20, 20
    frame = LocalFrame(float(raw.lat_rho[j, i]), float(raw.lon_rho[j, i]))
    g = GriddedCurrent(d / "croco_his.nc", frame, EPOCH, grid_file=d / "croco_grd.nc",
                       time_origin_utc="2020-05-01T00:00:00Z")
    assert g.vtransform == 2 and g.u_stag and g.v_stag
    h, zeta, hc = float(raw.h[j, i]), float(raw.zeta[1, j, i]), float(raw.hc)
    s, C = float(raw.s_rho[0]), float(raw.Cs_rho[0])
    z = zeta + (zeta + h) * (hc * s + h * C) / (hc + h)
    deepest = zeta - z
    u = 0.5 * (float(raw.u[1, 0, j, i - 1]) + float(raw.u[1, 0, j, i]))
    v = 0.5 * (float(raw.v[1, 0, j - 1, i]) + float(raw.v[1, 0, j, i]))
    a = float(raw.angle[j, i])
    vn, ve, _ = g.velocity_ned(259200.0, 0.0, 0.0, deepest)
    assert ve == pytest.approx(u * math.cos(a) - v * math.sin(a), abs=1e-6)
    assert vn == pytest.approx(u * math.sin(a) + v * math.cos(a), abs=1e-6)
    with pytest.raises(InputError, match="time_origin_utc"):
        GriddedCurrent(d / "croco_his.nc", frame, EPOCH, grid_file=d / "croco_grd.nc")


def test_not_a_netcdf_file(tmp_path):
    bad = tmp_path / "x.nc"
    bad.write_text("hello")
    with pytest.raises(InputError, match="cannot open as NetCDF") as e:
        GriddedCurrent(bad, FRAME, EPOCH)
    assert e.value.file == str(bad)


def test_regular_lat_lon_grid_hycom_style(tmp_path):
    """1-D lat/lon in 0..360, east/north velocities, no staggering (HYCOM layout)."""
    lat = np.linspace(41.40, 41.60, 11)
    lon = np.linspace(289.20, 289.40, 13)  # = -70.80 .. -70.60
    depth = np.array([0.0, 20.0, 50.0])
    LON, LAT = np.meshgrid(lon, lat)
    ue = np.zeros((1, 3, 11, 13))
    vn = np.zeros_like(ue)
    for k, d in enumerate(depth):
        ue[0, k] = 0.1 + 2.0 * (LAT - 41.5) - 0.002 * d
        vn[0, k] = -0.05 + 3.0 * (LON - 289.3) + 0.001 * d
    xr.Dataset({"water_u": (("time", "depth", "lat", "lon"), ue),
                "water_v": (("time", "depth", "lat", "lon"), vn)},
               coords={"lat": ("lat", lat, {"units": "degrees_north"}),
                       "lon": ("lon", lon, {"units": "degrees_east"}),
                       "depth": ("depth", depth, {"positive": "down"}),
                       "time": ("time", [0.0], {"units": "hours since 2020-05-01"})}
               ).to_netcdf(tmp_path / "hycom.nc")
    g = GriddedCurrent(tmp_path / "hycom.nc", FRAME, EPOCH)
    for la, lo, d in ((41.5, -70.7, 0.0), (41.47, -70.65, 35.0), (41.55, -70.75, 10.0)):
        n, e = FRAME.to_ne(la, lo)
        vn_, ve_, _ = g.velocity_ned(0.0, float(n), float(e), d)
        # linear in lat/lon index space, exactly reproduced up to the aeqd cell curvature
        assert ve_ == pytest.approx(0.1 + 2.0 * (la - 41.5) - 0.002 * d, abs=2e-4)
        assert vn_ == pytest.approx(-0.05 + 3.0 * (lo + 360 - 289.3) + 0.001 * d, abs=2e-4)


@pytest.mark.parametrize("units,values,match", [
    ("furlongs since 1970-01-01", [0.0, 7200.0], r"ocean_time:units: cannot decode time units "
                                                 r"'furlongs since 1970-01-01'"),
    ("seconds since 2020-05-01", [0.0, np.nan], r"ocean_time: time record 1 of 2 has no value"),
])
def test_undecodable_or_missing_time_records_are_named(tmp_path, units, values, match):
    path = tmp_path / "roms.nc"
    write_roms(path)
    with xr.open_dataset(path, decode_times=False) as ds:
        ds = ds.load()
    ds["ocean_time"] = ("ocean_time", np.array(values), {"units": units})
    bad = tmp_path / "bad.nc"
    ds.to_netcdf(bad)
    with pytest.raises(InputError, match=match) as e:
        GriddedCurrent(bad, FRAME, EPOCH)
    assert e.value.file == str(bad)


def test_land_velocity_points_are_masked_by_mask_u_and_mask_v(tmp_path):
    """A packed ROMS file decodes its land u/v points to the packing offset (here 0.34 m/s):
    mask_u/mask_v keep them out of the coastal cells, as NaN land points would be."""
    path = tmp_path / "land.nc"
    land = (slice(0, 3), slice(0, 3))
    write_roms(path, mask_land=land)
    with xr.open_dataset(path, decode_times=False) as ds:
        ds = ds.load()
    m = ds["mask_rho"].values
    mask_u, mask_v = m[:, :-1] * m[:, 1:], m[:-1, :] * m[1:, :]     # ROMS' own definition
    u, v = ds["u"].values.copy(), ds["v"].values.copy()
    u[:, :, mask_u == 0], v[:, :, mask_v == 0] = np.nan, np.nan
    clean = ds.assign(u=(ds["u"].dims, u), v=(ds["v"].dims, v))
    clean.to_netcdf(tmp_path / "nan.nc")
    u[:, :, mask_u == 0], v[:, :, mask_v == 0] = 0.34, 0.34
    packed = ds.assign(u=(ds["u"].dims, u), v=(ds["v"].dims, v))
    packed.to_netcdf(tmp_path / "nomask.nc")
    packed.assign(mask_u=(("eta_u", "xi_u"), mask_u),
                  mask_v=(("eta_v", "xi_v"), mask_v)).to_netcdf(tmp_path / "masked.nc")
    n, e = _grid()
    cn, ce = 0.5 * (n[2, 2] + n[3, 3]), 0.5 * (e[2, 2] + e[3, 3])   # a cell with a land corner
    want = GriddedCurrent(tmp_path / "nan.nc", FRAME, EPOCH).velocity_ned(0.0, cn, ce, 50.0)
    got = GriddedCurrent(tmp_path / "masked.nc", FRAME, EPOCH).velocity_ned(0.0, cn, ce, 50.0)
    old = GriddedCurrent(tmp_path / "nomask.nc", FRAME, EPOCH).velocity_ned(0.0, cn, ce, 50.0)
    assert got == pytest.approx(want, abs=1e-12)
    assert max(abs(a - b) for a, b in zip(old, want)) > 0.05     # what the masks prevent


def test_staggering_comes_from_the_dimension_names(tmp_path):
    """A C-grid is recognised by its xi_u/eta_v dimensions, an A-grid file whose velocity
    shares the rho dimensions is not taken for one by its sizes."""
    path = tmp_path / "roms.nc"
    write_roms(path)
    g = GriddedCurrent(path, FRAME, EPOCH)
    assert g.u_stag and g.v_stag
    from augdrake.environment.gridded import _staggered
    assert not _staggered("xi_rho", "xi_rho", ("xi_u",), NX - 1, NX)   # sizes alone would say yes
    assert _staggered("x_u", "x", ("xi_u",), NX - 1, NX)               # no names: the sizes
