import os
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
# Real field data, ocean models, tides and bathymetry live beside the repository (../shared/data);
# CI lays a copy there too.
SHARED_DATA = Path(os.environ.get("AUGDRAKE_SHARED_DATA", REPO.parent / "shared" / "data"))


@pytest.fixture(scope="session")
def shared_data() -> Path:
    if not SHARED_DATA.is_dir():
        pytest.fail(f"shared data folder not found at {SHARED_DATA} (set AUGDRAKE_SHARED_DATA)")
    return SHARED_DATA


@pytest.fixture
def model_grid(tmp_path):
    """``model_grid(lat0, lat1, lon0, lon1, east_mps)``: a one-record HYCOM-style ocean model
    (1-D lat/lon, 0-50 m) with a uniform eastward current, written to tmp_path; its path."""
    def write(lat0, lat1, lon0, lon1, east_mps=0.5, name="model.nc"):
        import numpy as np
        import xarray as xr
        lat, lon = np.linspace(lat0, lat1, 5), np.linspace(lon0, lon1, 7)
        ue = np.full((1, 3, 5, 7), float(east_mps))
        path = tmp_path / name
        xr.Dataset({"water_u": (("time", "depth", "lat", "lon"), ue),
                    "water_v": (("time", "depth", "lat", "lon"), np.zeros_like(ue))},
                   coords={"lat": ("lat", lat, {"units": "degrees_north"}),
                           "lon": ("lon", lon, {"units": "degrees_east"}),
                           "depth": ("depth", [0.0, 20.0, 50.0], {"positive": "down"}),
                           "time": ("time", [0.0], {"units": "hours since 2021-01-01"})}
                   ).to_netcdf(path)
        return path
    return write
