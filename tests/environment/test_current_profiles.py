"""Depth-stratified current tables: augdrake CSV, inline YAML, legacy 3-header-line CSV."""
import numpy as np
import pytest

from augdrake.environment import profiles as P
from augdrake.errors import InputError


@pytest.fixture(scope="module")
def kolumbo(test_data):
    return test_data / "currents" / "kolumbo"


def test_legacy_kolumbo_mean_profile(kolumbo):
    f = kolumbo / "ocean_current_avg_dive_a_mean.csv"
    prof = P.read_legacy_csv(f, "velocity")
    rows = [list(map(float, ln.split(","))) for ln in f.read_text().splitlines()[3:] if ln.strip()]
    (n0, e0, d0), (n1, e1, d1) = rows[0], rows[1]
    assert prof.velocity_ned(0, 0, 0, d0) == pytest.approx((n0, e0, 0.0))
    assert prof.velocity_ned(0, 0, 0, 0.0) == pytest.approx((n0, e0, 0.0))  # held above
    mid = prof.velocity_ned(0, 0, 0, 0.5 * (d0 + d1))
    assert mid == pytest.approx((0.5 * (n0 + n1), 0.5 * (e0 + e1), 0.0))
    nl, el, dl = rows[-1]
    assert prof.velocity_ned(0, 0, 0, dl + 500) == pytest.approx((nl, el, 0.0))  # held below
    # the smoothed North column is a box mean of the raw u_vel (README): check one depth
    raw = np.genfromtxt(kolumbo / "ocean_current_avg_dive_a.csv", delimiter=",", names=True)
    sel = (raw["depth"] >= 44.5) & (raw["depth"] <= 55.5) & np.isfinite(raw["u_vel"])
    assert prof.velocity_ned(0, 0, 0, 50.0)[0] == pytest.approx(raw["u_vel"][sel].mean(), abs=0.01)


def test_random_depths_match_numpy_interp(kolumbo):
    f = kolumbo / "ocean_current_avg_dive_e_mean.csv"
    prof = P.read_legacy_csv(f, "velocity")
    a = np.loadtxt(f, delimiter=",", skiprows=3)
    rng = np.random.default_rng(3)
    depths = rng.uniform(0, 200, 300)
    depths[::2] = rng.uniform(0, 200, 150)[::-1]  # jumps of many rows: no stale index
    for d in depths:
        vn, ve, _ = prof.velocity_ned(0, 0, 0, d)
        assert vn == pytest.approx(np.interp(d, a[:, 2], a[:, 0]))
        assert ve == pytest.approx(np.interp(d, a[:, 2], a[:, 1]))


def test_legacy_ratio_uses_the_north_column(kolumbo):
    f = kolumbo / "ocean_current_avg_dive_g_mean.csv"
    ratio = P.read_legacy_csv(f, "ratio")
    a = np.loadtxt(f, delimiter=",", skiprows=3)
    assert ratio(a[3, 2]) == pytest.approx(a[3, 0])


def test_legacy_header_is_validated(tmp_path, kolumbo):
    lines = (kolumbo / "ocean_current_avg_dive_f_mean.csv").read_text().splitlines()
    two = tmp_path / "two_headers.csv"
    two.write_text("\n".join([lines[0], lines[2]] + lines[3:]))  # a header line lost
    with pytest.raises(InputError, match="line 3") as e:
        P.read_legacy_csv(two, "velocity")
    assert e.value.line == 3 and e.value.file == str(two)
    bad = tmp_path / "nonmono.csv"
    bad.write_text("\n".join(lines[:3] + [lines[4], lines[3]] + lines[5:]))
    with pytest.raises(InputError, match="non-monotonic depth") as e:
        P.read_legacy_csv(bad, "velocity")
    assert e.value.line == 5
    with pytest.raises(InputError, match="meaning"):
        P.read_legacy_csv(bad, "currents")


def test_raw_dive_file_is_not_a_profile(kolumbo):
    with pytest.raises(InputError, match="unknown column 'depth'") as e:
        P.read_profile_csv(kolumbo / "ocean_current_avg_dive_a.csv")
    assert e.value.line == 1


PROFILE = """# augdrake-profile: 1
# time_utc: 2026-03-01T00:00:00Z
depth_m,east_mps,north_mps,up_mps
0,0.120,-0.050,0
10,0.100,-0.040,
25,0.060,,0
60,0.020,0.000,-0.01
"""


def test_profile_csv_blank_cells_and_signs(tmp_path):
    f = tmp_path / "p.csv"
    f.write_text(PROFILE)
    prof = P.read_profile_csv(f)
    assert prof.velocity_ned(0, 0, 0, 10) == pytest.approx((-0.04, 0.10, 0.0))
    # north is blank at 25 m: interpolated between 10 m (-0.04) and 60 m (0.0)
    assert prof.velocity_ned(0, 0, 0, 25)[0] == pytest.approx(-0.04 + 0.04 * 15 / 50)
    # up = -0.01 at 60 m is sinking water: + down in NED (ROS bug 5)
    assert prof.velocity_ned(0, 0, 0, 60)[2] == pytest.approx(0.01)
    assert prof.velocity_ned(0, 0, 0, 100) == pytest.approx((0.0, 0.02, 0.01))


def test_profile_below_modes_and_time_varying(tmp_path):
    f = tmp_path / "p.csv"
    f.write_text(PROFILE)
    with pytest.raises(InputError, match="below the deepest"):
        P.read_profile_csv(f, below="error").velocity_ned(0, 0, 0, 61)
    assert P.read_profile_csv(f, below="zero").velocity_ned(0, 0, 0, 61)[1] == 0.0
    tv = tmp_path / "tv.csv"
    tv.write_text("time_s,depth_m,east_mps,north_mps\n0,0,0.0,0.0\n0,100,0.2,0.0\n"
                  "3600,0,1.0,0.0\n3600,100,1.0,0.4\n")
    prof = P.read_profile_csv(tv)
    # bilinear in time and depth
    assert prof.velocity_ned(1800, 0, 0, 50) == pytest.approx((0.1, 0.5 * (0.1 + 1.0), 0.0))
    assert prof.velocity_ned(-5, 0, 0, 50)[1] == pytest.approx(0.1)


@pytest.mark.parametrize("text,line,msg", [
    ("depth_m,east_mps,north_mps\n0,0.1,0\n0,0.2,0\n", 3, "duplicate depth"),
    ("depth_m,east_mps,north_mps\n0,0.1,0\n20,0.2,0\n10,0.1,0\n", 4, "non-monotonic depth"),
    ("depth_m,east_mps\n0,0.1\n", 1, "missing column north_mps"),
    ("depth_m,east_mps,north_mps,speed\n0,0.1,0,1\n", 1, "unknown column 'speed'"),
    ("depth_m,east_mps,north_mps\n0,0.1\n", 2, "expected 3 cells"),
    ("depth_m,east_mps,north_mps\n-3,0.1,0\n", 2, "depth_m must be >= 0"),
    ("depth_m,east_mps,north_mps\n0,x,0\n", 2, "not a number"),
])
def test_bad_profile_files(tmp_path, text, line, msg):
    f = tmp_path / "bad.csv"
    f.write_text(text)
    with pytest.raises(InputError, match=msg) as e:
        P.read_profile_csv(f)
    assert e.value.file == str(f) and e.value.line == line


def test_inline_profile():
    prof = P.profile_from_lists([0, 10, 25, 60], [0.12, 0.10, 0.06, 0.02],
                                [-0.05, -0.04, -0.02, 0.0])
    assert prof.velocity_ned(0, 0, 0, 17.5) == pytest.approx((-0.03, 0.08, 0.0))
    with pytest.raises(InputError, match="depth_m must increase"):
        P.profile_from_lists([0, 10, 5], [0, 0, 0], [0, 0, 0])


def test_pchip_profile_is_monotone_c1_and_through_the_rows(kolumbo):
    f = kolumbo / "ocean_current_avg_dive_a_mean.csv"
    lin = P.read_legacy_csv(f, "velocity")
    pch = P.read_legacy_csv(f, "velocity", interp="pchip")
    a = np.loadtxt(f, delimiter=",", skiprows=3)
    for n, _, d in a[::37]:
        assert pch.velocity_ned(0, 0, 0, d)[0] == pytest.approx(n, abs=1e-12)
    for k in range(10, 200, 17):
        (n0, _, d0), (n1, _, d1) = a[k], a[k + 1]
        for x in np.linspace(d0, d1, 7):
            v = pch.velocity_ned(0, 0, 0, x)[0]
            assert min(n0, n1) - 1e-12 <= v <= max(n0, n1) + 1e-12  # no overshoot
        # C1 at a row: one-sided slopes agree (the linear table's do not, in general)
        h = 1e-5
        left = (pch.velocity_ned(0, 0, 0, d1)[0] - pch.velocity_ned(0, 0, 0, d1 - h)[0]) / h
        right = (pch.velocity_ned(0, 0, 0, d1 + h)[0] - pch.velocity_ned(0, 0, 0, d1)[0]) / h
        assert left == pytest.approx(right, abs=1e-3)
    assert lin.velocity_ned(0, 0, 0, 1000.0) == pch.velocity_ned(0, 0, 0, 1000.0)  # held below
    with pytest.raises(InputError, match="interp"):
        P.DepthTable([0, 1, 2], [0, 1, 2], interp="spline")
