"""FVCOM unstructured-mesh currents on a synthetic mesh with an analytic field."""
import numpy as np
import pytest
import xarray as xr

from augdrake.environment import tidal as T
from augdrake.environment.currents import CurrentConfig, LayerConfig, make_current_source
from augdrake.environment.fvcom import FvcomCurrent
from augdrake.errors import InputError
from augdrake.geo import LocalFrame

FRAME = LocalFrame(41.50, -70.70)
EPOCH = T.parse_utc("2020-05-01T00:00:00Z")


def write_fvcom(path):
    # 3 x 3 nodes, 2 km apart -> 8 triangles
    n = np.repeat([-2000.0, 0.0, 2000.0], 3)
    e = np.tile([-2000.0, 0.0, 2000.0], 3)
    lat, lon = FRAME.to_latlon(n, e)
    tri = []
    for r in range(2):
        for c in range(2):
            a, b, d, f = 3 * r + c, 3 * r + c + 1, 3 * (r + 1) + c, 3 * (r + 1) + c + 1
            tri += [(a, b, f), (a, f, d)]
    nv = np.array(tri).T + 1  # 1-based
    h = 40.0 + 5.0 * np.arange(9)
    sig = np.linspace(-0.05, -0.95, 10)
    siglay = np.repeat(sig[:, None], 9, axis=1)
    zeta = np.array([np.zeros(9), np.full(9, 0.4)])
    nele = nv.shape[1]
    u = np.zeros((2, 10, nele))
    v = np.zeros_like(u)
    for rec in range(2):
        for k in range(nele):
            nodes = nv[:, k] - 1
            depth = (-sig[:, None] * (h[nodes] + zeta[rec, nodes])).mean(axis=1)
            u[rec, :, k] = 0.01 * k - 0.002 * depth + 0.05 * rec
            v[rec, :, k] = -0.02 * k + 0.001 * depth
    xr.Dataset({"nv": (("three", "nele"), nv), "u": (("time", "siglay", "nele"), u),
                "v": (("time", "siglay", "nele"), v), "h": (("node",), h),
                "zeta": (("time", "node"), zeta), "siglay": (("siglay", "node"), siglay),
                "lat": (("node",), np.asarray(lat)), "lon": (("node",), np.asarray(lon))},
               coords={"time": ("time", [0.0, 1.0 / 24.0],
                                 {"units": "days since 2020-05-01 00:00:00"})}
               ).to_netcdf(path)
    return n, e, nv - 1


def test_element_constant_linear_in_depth_and_time(tmp_path):
    n, e, nv = write_fvcom(tmp_path / "fv.nc")
    f = FvcomCurrent(tmp_path / "fv.nc", FRAME, EPOCH)
    for k in range(nv.shape[1]):
        cn, ce = n[nv[:, k]].mean(), e[nv[:, k]].mean()
        for d in (5.0, 20.0):
            vn, ve, vd = f.velocity_ned(1800.0, cn, ce, d)
            assert ve == pytest.approx(0.01 * k - 0.002 * d + 0.025, abs=1e-9)
            assert vn == pytest.approx(-0.02 * k + 0.001 * d, abs=1e-9)
    with pytest.raises(InputError, match="outside the FVCOM mesh"):
        f.velocity_ned(0.0, 5000.0, 0.0, 1.0)
    with pytest.raises(InputError, match="outside the model records"):
        f.velocity_ned(7200.0, 0.0, 0.0, 1.0)
    # What the checks before a run ask: the mesh's extent and the records' span.
    cn, ce = n[nv[:, 0]].mean(), e[nv[:, 0]].mean()
    assert f.covers(cn, ce) and not f.covers(5000.0, 0.0)
    assert f.time_span_unix() == (EPOCH, EPOCH + 3600.0)
    held = FvcomCurrent(tmp_path / "fv.nc", FRAME, EPOCH, outside="hold")
    assert held.covers(5000.0, 0.0) and held.time_span_unix() is None


def test_fvcom_detected_as_gridded_layer(tmp_path):
    write_fvcom(tmp_path / "fv.nc")
    cfg = CurrentConfig(layers=[LayerConfig(type="gridded", file=tmp_path / "fv.nc")])
    field = make_current_source(cfg, FRAME, "2020-05-01T00:00:00Z")
    assert isinstance(field.layers[0].source, FvcomCurrent)
    assert all(np.isfinite(field.velocity_ned(0.0, 100.0, -300.0, 10.0)))
