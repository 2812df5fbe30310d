"""An ocean-model DEM (GETM-style ``topo.nc``: ``bathymetry`` on ``latc``/``lonc``, 1 km): its
coordinates found by CF attributes or named in the scenario, and resampled at a spacing that
follows the source's."""

import math
import subprocess
import sys

import numpy as np
import pytest
from scipy.io import netcdf_file

from augdrake.environment.dem import (
    DemConfig, MAX_DEFAULT_REFINEMENT, default_resolution, load_dem, read_netcdf)
from augdrake.errors import InputError
from augdrake.geo import LocalFrame
from augdrake.scenario import MISSIONS_DIR

LAT0, LON0 = 41.545, -70.69          # the default mission's start, in the middle of the grid
DLAT, DLON = 0.009, 0.012            # 1001 m and 1000 m at 41.5 N
NLAT, NLON = 67, 81                  # 66 km x 80 km
FRAME = LocalFrame(LAT0, LON0)


def truth(lat, lon):
    """The synthetic seafloor, linear in lat/lon (so bilinear in the source is exact):
    40 m at the origin, deepening 100 m per degree north and 50 m per degree east."""
    return 40.0 + 100.0 * (np.asarray(lat) - LAT0) + 50.0 * (np.asarray(lon) - LON0)


def write_getm_topo(path, *, two_d=True, cf=True, corners=True, standard_name=None):
    """A GETM-like spherical topo file: depth positive down, land as missing_value -10.

    ``two_d``: latc/lonc on every node (etac, xic), as GETM writes them, else 1-D coordinate
    variables latc(latc), lonc(lonc); ``corners``: the cell-corner latx/lonx one node larger;
    ``cf``: CF units on the coordinates."""
    lat = LAT0 + DLAT * (np.arange(NLAT) - NLAT // 2)
    lon = LON0 + DLON * (np.arange(NLON) - NLON // 2)
    LON, LAT = np.meshgrid(lon, lat)
    depth = truth(LAT, LON)
    depth[:10, :10] = -10.0                       # a patch of land in the south-west corner
    with netcdf_file(str(path), "w") as f:
        ydim, xdim = ("etac", "xic") if two_d else ("latc", "lonc")
        f.createDimension(ydim, NLAT)
        f.createDimension(xdim, NLON)
        for name, values, units in (("latc", LAT if two_d else lat, "degrees_north"),
                                    ("lonc", LON if two_d else lon, "degrees_east")):
            v = f.createVariable(name, "d", (ydim, xdim) if two_d else (name,))
            v[:] = values
            if cf:
                v.units = units
        if corners:
            f.createDimension("etax", NLAT + 1)
            f.createDimension("xix", NLON + 1)
            cx, cy = np.meshgrid(np.r_[lon - DLON / 2, lon[-1] + DLON / 2],
                                 np.r_[lat - DLAT / 2, lat[-1] + DLAT / 2])
            for name, values, units in (("latx", cy, "degrees_north"),
                                        ("lonx", cx, "degrees_east")):
                v = f.createVariable(name, "d", ("etax", "xix"))
                v[:] = values
                if cf:
                    v.units = units
        g = f.createVariable("grid_type", "i", ())
        g[...] = 2                                         # GETM: spherical
        b = f.createVariable("bathymetry", "f", (ydim, xdim))
        b[:] = depth.astype(np.float32)
        b.units = "m"
        b.long_name = "bathymetry"
        b.missing_value = np.float32(-10.0)
        if standard_name:
            b.standard_name = standard_name
    return path


def test_default_spacing_follows_the_source():
    assert default_resolution(9.26) == pytest.approx(9.26)      # survey grids: their own
    assert default_resolution(30.0) == pytest.approx(10.0)      # refined to 10 m, 3x
    assert default_resolution(463.0) == pytest.approx(115.75)   # GEBCO 15": 4x, not 46x
    assert default_resolution(1000.0) == pytest.approx(250.0)   # a 1 km model grid
    assert default_resolution(10_000.0) == pytest.approx(375.0)  # at most tile_m / 4
    assert MAX_DEFAULT_REFINEMENT == 4.0


@pytest.mark.parametrize("two_d", [True, False], ids=["2-D latc/lonc", "1-D latc/lonc"])
def test_getm_grid_found_by_cf_attributes_and_resampled_at_a_quarter_cell(tmp_path, two_d):
    p = write_getm_topo(tmp_path / "topo.nc", two_d=two_d,
                        standard_name="sea_floor_depth_below_geoid")   # sign from CF too
    src = read_netcdf(p)
    assert src.geographic and src.depth.shape == (NLAT, NLON)
    assert src.x[1] - src.x[0] == pytest.approx(DLON) and src.y[1] - src.y[0] == pytest.approx(DLAT)
    assert np.isnan(src.depth[:10, :10]).all() and np.isfinite(src.depth[10:, 10:]).all()

    dem = load_dem(DemConfig(file=p), FRAME)
    east_spacing = DLON * 111_320.0 * math.cos(math.radians(LAT0))
    # the finer of the two source spacings (east, 999.8 m at the grid's middle latitude) / 4
    assert dem.res == pytest.approx(min(east_spacing, DLAT * 111_320.0) / 4, rel=1e-6)
    assert dem.res == pytest.approx(249.95, abs=0.01)
    assert 260 <= dem.shape[0] <= 268 and 316 <= dem.shape[1] <= 324    # 66 x 80 km
    # Depth at known points: the origin (40 m), and 20 km north-east of it.
    assert dem.depth_at(0.0, 0.0) == pytest.approx(40.0, abs=0.01)
    lat, lon = FRAME.to_latlon(20_000.0, 20_000.0)
    assert dem.depth_at(20_000.0, 20_000.0) == pytest.approx(float(truth(lat, lon)), abs=0.02)
    assert float(truth(lat, lon)) == pytest.approx(70.0, abs=0.1)
    # Land is unknown bottom, not -10 m of water.
    lat_land, lon_land = LAT0 - DLAT * 30, LON0 - DLON * 37
    assert np.isnan(dem.depth_at(*FRAME.to_ne(lat_land, lon_land)))


def test_cell_corners_are_not_taken_for_the_node_coordinates(tmp_path):
    p = write_getm_topo(tmp_path / "topo.nc", two_d=True, corners=True)
    src = read_netcdf(p, z_positive="down")
    assert src.depth.shape == (NLAT, NLON) and src.x[0] == pytest.approx(LON0 - DLON * 40)


@pytest.mark.parametrize("attrs", [
    {"latc": {"standard_name": "latitude"}, "lonc": {"standard_name": "longitude"}},
    {"latc": {"units": "degrees", "axis": "Y"}, "lonc": {"units": "degrees", "axis": "X"}},
], ids=["standard_name", "degrees+axis"])
def test_other_cf_attributes_identify_the_coordinates(tmp_path, attrs):
    p = write_getm_topo(tmp_path / "topo.nc", cf=False, corners=False)
    with netcdf_file(str(p), "a") as f:
        for name, kv in attrs.items():
            for k, val in kv.items():
                setattr(f.variables[name], k, val)
    src = read_netcdf(p, z_positive="down")
    assert src.geographic and src.x[0] == pytest.approx(LON0 - 40 * DLON)
    assert src.y[0] == pytest.approx(LAT0 - 33 * DLAT)


def test_coordinates_without_attributes_are_named_in_the_config(tmp_path):
    p = write_getm_topo(tmp_path / "topo.nc", cf=False, corners=False)
    with pytest.raises(InputError, match="no lat/lon or x/y coordinate variables.*x_variable"):
        read_netcdf(p, z_positive="down")
    with pytest.raises(InputError, match="cannot tell the sign of variable 'bathymetry'"):
        read_netcdf(p, x_variable="lonc", y_variable="latc")
    dem = load_dem(DemConfig(file=p, x_variable="lonc", y_variable="latc", z_positive="down",
                             resolution_m=500.0), FRAME)
    assert dem.res == 500.0
    assert dem.depth_at(0.0, 0.0) == pytest.approx(40.0, abs=0.01)
    with pytest.raises(InputError, match="x_variable: 'lonq' is not a variable of topo.nc "
                                         r"\(it has bathymetry, grid_type, latc, lonc\)"):
        read_netcdf(p, x_variable="lonq", y_variable="latc", z_positive="down")


def test_curvilinear_coordinates_are_refused_with_a_reason(tmp_path):
    p = write_getm_topo(tmp_path / "topo.nc", corners=False)
    with netcdf_file(str(p), "a") as f:
        lon = f.variables["lonc"]
        lon[:] = lon[:] + 0.002 * np.arange(NLAT)[:, None]    # a sheared (rotated) grid
    with pytest.raises(InputError, match="varies along both grid axes"):
        read_netcdf(p, z_positive="down")


SCENARIO = f"""
name: getm
origin: {{lat_deg: {LAT0}, lon_deg: {LON0}}}
start_utc: "2021-04-10T14:52:00Z"
duration_s: 600
vehicles:
  - name: glider1
    vehicle: field
    start: {{north_m: 0.0, east_m: 0.0}}
    mission:
      slocum:
        file: {MISSIONS_DIR / "buzzards_bay" / "missions" / "bb_yo.mi"}
    sensors:
      altimeter: {{period_s: 4.0, max_range_m: 60.0}}
environment:
  bathymetry:
    file: topo.nc
    x_variable: {{x}}
    y_variable: latc
    z_positive: down
"""


def _check(tmp_path, x):
    p = tmp_path / "getm.yaml"
    p.write_text(SCENARIO.replace("{x}", x))
    return p, subprocess.run([sys.executable, "-m", "augdrake.cli.main", "scenario", "check",
                              str(p)], capture_output=True, text=True, cwd=tmp_path)


def test_scenario_names_the_coordinates(tmp_path):
    write_getm_topo(tmp_path / "topo.nc", cf=False)
    p, r = _check(tmp_path, "lonc")
    assert r.returncode == 0, r.stderr
    # 53 km around the mission (25 km window margin) at 250 m, not 8074 x 6610 nodes at 10 m
    assert "at 249.9 m" in r.stdout, r.stdout


def test_a_wrongly_named_coordinate_is_one_line_at_its_scenario_line(tmp_path):
    write_getm_topo(tmp_path / "topo.nc", cf=False)
    p, r = _check(tmp_path, "lon_c")
    assert r.returncode == 2 and "Traceback" not in r.stderr
    lines = r.stderr.strip().splitlines()
    line_no = SCENARIO.splitlines().index("    x_variable: {x}") + 1     # the file's line
    assert len(lines) == 1
    assert lines[0].endswith(f"{p.resolve()}:{line_no}: bathymetry.x_variable: 'lon_c' is not a "
                             "variable of topo.nc (it has bathymetry, grid_type, latc, latx, "
                             "lonc, lonx)")


def test_one_coordinate_named_without_the_other_is_a_scenario_error(tmp_path):
    from augdrake.scenario import load_scenario
    write_getm_topo(tmp_path / "topo.nc", cf=False)
    p = tmp_path / "getm.yaml"
    p.write_text(SCENARIO.replace("    y_variable: latc\n", "").replace("{x}", "lonc"))
    with pytest.raises(InputError) as e:
        load_scenario(p)
    # the section's line (its first key), as for every cross-field check of a section
    assert e.value.file == str(p)
    assert e.value.line == SCENARIO.splitlines().index("    file: topo.nc") + 1
    assert e.value.field == "environment.bathymetry.y_variable"
    assert "name both coordinate variables" in e.value.message
