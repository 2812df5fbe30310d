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
    from augdrake.io.trajectory import NAMES, TrajectoryWriter, read_trajectory_csv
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
    assert tuple(got) == ref.dtype.names == NAMES
    for n in NAMES:
        np.testing.assert_array_equal(got[n], ref[n])   # bit-identical, NaN where NaN
    # Header only (a run interrupted before its first row) and a single row.
    w = TrajectoryWriter(tmp_path / "empty.csv")
    w.close()
    assert all(len(v) == 0 for v in read_trajectory_csv(tmp_path / "empty.csv").values())
    w = TrajectoryWriter(tmp_path / "one.csv")
    w.write(rows[0])
    w.close()
    one = read_trajectory_csv(tmp_path / "one.csv")
    assert one["time"].shape == (1,) and one["time"][0] == float(f"{rows[0, 0]:.9g}")
