"""Gauss-Markov current variability: exact discretisation statistics and reproducibility."""
import math

import numpy as np
import pytest

from augdrake.environment.currents import GaussMarkovCurrent

TAU, SIGMA, MU = 1800.0, 0.03, 0.01


@pytest.mark.parametrize("dt_frac,n", [(0.1, 1_000_000), (1.0, 1_000_000), (0.01, 4_000_000)])
def test_stationary_statistics(dt_frac, n):
    gm = GaussMarkovCurrent(TAU, (SIGMA, 0.0, 0.0), (MU, 0.0, 0.0), seed=11,
                            knot_s=dt_frac * TAU)
    x = gm.knots(n)[:, 0]
    assert x.mean() == pytest.approx(MU, abs=4 * SIGMA * math.sqrt(2 / (n * dt_frac)))
    assert x.var() == pytest.approx(SIGMA ** 2, rel=0.02)
    lag = int(round(1.0 / dt_frac))
    d = x - x.mean()
    rho = np.dot(d[:-lag], d[lag:]) / np.dot(d, d)
    assert rho == pytest.approx(math.exp(-1.0), abs=0.02)


def test_same_seed_same_path_any_query_order():
    a = GaussMarkovCurrent(TAU, (0.03, 0.02, 0.0), seed=5, stream=2)
    b = GaussMarkovCurrent(TAU, (0.03, 0.02, 0.0), seed=5, stream=2)
    ts = np.linspace(0, 5e5, 997)
    fwd = [a.velocity_ned(t, 0, 0, 0) for t in ts]
    back = [b.velocity_ned(t, 0, 0, 0) for t in ts[::-1]][::-1]
    assert fwd == back  # bit-identical
    other = GaussMarkovCurrent(TAU, (0.03, 0.02, 0.0), seed=5, stream=3)
    assert other.velocity_ned(1000.0, 0, 0, 0) != fwd[2]
    # the vertical component has sigma 0 and stays exactly at its mean
    assert all(v[2] == 0.0 for v in fwd)
    # components are independent streams
    k = a.knots(20000)
    assert abs(np.corrcoef(k[:, 0], k[:, 1])[0, 1]) < 0.1


def test_state_is_never_reset_and_retune_keeps_the_past():
    gm = GaussMarkovCurrent(600.0, (0.05, 0.05, 0.0), seed=1, knot_s=10.0)
    before = [gm.velocity_ned(t, 0, 0, 0) for t in range(0, 5000, 7)]
    # consecutive knots are strongly correlated (a white-noise "GM" would not be)
    k = gm.knots(2000)[:, 0]
    assert np.corrcoef(k[:-1], k[1:])[0, 1] > 0.95
    gm.retune(3000.0, sigma_mps=(0.0, 0.0, 0.0))
    after = [gm.velocity_ned(t, 0, 0, 0) for t in range(0, 5000, 7)]
    assert after[: 3000 // 7] == before[: 3000 // 7]
    # with sigma 0 the process decays toward the mean from its current value, not reset
    v3010 = gm.velocity_ned(3010.0, 0, 0, 0)[0]
    v3000 = gm.velocity_ned(3000.0, 0, 0, 0)[0]
    assert v3010 == pytest.approx(v3000 * math.exp(-10 / 600.0), rel=1e-9)
    assert v3000 != 0.0


def test_start_at_mean_option():
    gm = GaussMarkovCurrent(600.0, (0.05, 0.05, 0.0), (0.2, -0.1, 0.0), seed=1, start="mean")
    assert gm.velocity_ned(0.0, 0, 0, 0) == (0.2, -0.1, 0.0)
