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
