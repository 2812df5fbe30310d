"""Fast paths taken for speed (issue 8) give the results of the general code they replace."""

from __future__ import annotations

import numpy as np

from augdrake.systems.range_sensors import Dvl, DvlConfig


def test_dvl_water_track_pseudo_inverse_equals_least_squares():
    rng = np.random.default_rng(8)
    for beam_angle in (20.0, 30.0, 45.0):
        dvl = Dvl(DvlConfig(beam_angle_deg=beam_angle, mount_yaw_deg=float(rng.uniform(0, 90))))
        B = dvl.beams.dirs_b
        for _ in range(200):
            radial = B @ rng.normal(0.0, 0.5, 3) + rng.normal(0.0, 0.01, len(B))
            ref, *_ = np.linalg.lstsq(B, radial, rcond=None)
            np.testing.assert_allclose(dvl.water_track_solver() @ radial, ref, rtol=0,
                                       atol=1e-13)


def test_trajectory_csv_reader_equals_genfromtxt(tmp_path):
    from augdrake.io.trajectory import HEADERS, NAMES, TrajectoryWriter, read_trajectory_csv
    rng = np.random.default_rng(3)
    rows = rng.normal(0.0, 1e3, (500, len(NAMES))) * 10.0 ** rng.integers(-8, 4, (500, 1))
    rows[::7, 5] = np.nan
    rows[3, 2] = np.inf
    w = TrajectoryWriter(tmp_path / "t.csv")
    for r in rows:
        w.write(r)
    w.close()
    ref = np.genfromtxt(tmp_path / "t.csv", delimiter=",", names=True)
    got = read_trajectory_csv(tmp_path / "t.csv")
    assert tuple(got) == NAMES and ref.dtype.names == HEADERS     # the file says the units
    assert HEADERS[:4] == ("time_s", "north_m", "east_m", "depth_m")
    for n, h in zip(NAMES, HEADERS):
        np.testing.assert_array_equal(got[n], ref[h])   # bit-identical, NaN where NaN
    # Header only (a run interrupted before its first row) and a single row.
    w = TrajectoryWriter(tmp_path / "empty.csv")
    w.close()
    assert all(len(v) == 0 for v in read_trajectory_csv(tmp_path / "empty.csv").values())
    w = TrajectoryWriter(tmp_path / "one.csv")
    w.write(rows[0])
    w.close()
    one = read_trajectory_csv(tmp_path / "one.csv")
    assert one["time"].shape == (1,) and one["time"][0] == float(f"{rows[0, 0]:.9g}")


def test_trajectory_writer_batched_latlon_equals_per_row_geodesy(tmp_path):
    """Lat/lon filled at flush time (one vectorized projection call) are the per-row values."""
    from augdrake.geo import LocalFrame
    from augdrake.io.trajectory import NAMES, TrajectoryWriter, read_trajectory_csv
    frame = LocalFrame(41.52, -70.67)
    rng = np.random.default_rng(5)
    w = TrajectoryWriter(tmp_path / "ll.csv", latlon=frame.to_latlon, flush_every_s=0.0)
    ref = []
    for i in range(300):
        n, e = rng.normal(0.0, 2e4, 2)
        lat, lon = frame.to_latlon(n, e)
        ref.append((float(lat), float(lon)))
        row = [float(i), n, e, 10.0, 0.0, 0.0] + [0.0] * (len(NAMES) - 6)
        w.write(row)
        if i == 150:
            w.flush()
    w.close()
    got = read_trajectory_csv(tmp_path / "ll.csv")
    ref = np.array(ref)
    np.testing.assert_array_equal(got["latitude"], [float(f"{v:.9g}") for v in ref[:, 0]])
    np.testing.assert_array_equal(got["longitude"], [float(f"{v:.9g}") for v in ref[:, 1]])
    assert got["time"].tolist() == list(range(300))


def test_dvl_scalar_water_track_equals_the_least_squares_of_the_noisy_beams():
    """Dvl.ping's water track, v_rel + pinv(B) noise with R_NB^T c written out, against the
    general form: lstsq of the four radial velocities B (v + w x r - R_NB^T c) + noise."""
    from augdrake.systems.bathymetry import rotation_ned_body
    rng = np.random.default_rng(5)
    dvl = Dvl(DvlConfig(mount_offset_m=(0.3, 0.05, 0.1), sigma_mps=0.01))
    dvl._measured = lambda state, get_query: None          # deep water: no bottom in range
    B = dvl.beams.dirs_b
    for k in range(100):
        x = np.concatenate([[0.0, 0.0, 500.0], rng.uniform(-0.6, 0.6, 2),
                            [rng.uniform(-np.pi, np.pi)], rng.normal(0, 0.4, 3),
                            rng.normal(0, 0.05, 3)])
        c = rng.normal(0.0, 0.3, 3)
        got, ranges = dvl.ping(4.0 * k, x, lambda: None, c.tolist())
        ping = int(round(4.0 * k / dvl.cfg.period_s))            # the ping index of t
        noise = np.array(dvl._noise_v.normals(ping)) * dvl.cfg.sigma_mps
        v = x[6:9] + np.cross(x[9:12], dvl.p_BS) - rotation_ned_body(*x[3:6]).T @ c
        ref, *_ = np.linalg.lstsq(B, B @ v + noise, rcond=None)
        np.testing.assert_allclose(got[0:3], ref, rtol=0, atol=1e-12)
        assert got[3] == 1.0 and got[4] == 2.0            # valid, water track
        assert np.isnan(ranges).all()


def test_range_bound_descent_in_floats_equals_the_matrix_product():
    """RangeSensor.steepest_descent sums the few beams' body directions times the NED down
    axis in Python floats: bit-identical to max(dirs_b @ down_b), so the out-of-range skips
    (and the counters of measured and skipped pings) are the ones the numpy form gives."""
    import math

    from augdrake.systems.range_sensors import Altimeter, AltimeterConfig
    rng = np.random.default_rng(11)
    sensors = [Altimeter(AltimeterConfig(tilt_forward_deg=float(rng.uniform(0, 40)),
                                         cone_half_angle_deg=float(rng.uniform(1, 15))))
               for _ in range(3)]
    sensors += [Dvl(DvlConfig(beam_angle_deg=float(rng.uniform(15, 40)),
                              mount_yaw_deg=float(rng.uniform(0, 90)))) for _ in range(3)]
    for s in sensors:
        B = s.beams.dirs_b
        for _ in range(3000):
            x = np.zeros(12)
            x[3:6] = rng.uniform(-math.pi / 2, math.pi / 2, 3)
            phi, th = x[3], x[4]
            down = np.array([-math.sin(th), math.cos(th) * math.sin(phi),
                             math.cos(th) * math.cos(phi)])
            assert s.steepest_descent(x) == float((B @ down).max())
