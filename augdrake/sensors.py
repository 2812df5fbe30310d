"""Navigation-sensor models (pure, Drake-free): pressure <-> depth, GPS acquisition, compass,
attitude, USBL, battery energy, and the seeded noise they share.

Conventions (spec environment.md section 8): SI units and NED inside; depth is +down; headings
in [0, 2 pi); pressures are *gauge* (sea pressure, no atmosphere) in Pa. The glider's own
quirks are reproduced on purpose: ``m_depth`` is ``m_pressure / u_bar_per_meter`` clipped at 0,
which over-reads true depth in sea water by about 1 %; the GPS only fixes with the antenna out
of the water after an acquisition delay.

Randomness: every stochastic value is a pure function of (seed, stream, sample index), drawn
with ``numpy.random.default_rng([seed, stream, k])``. The Drake systems evaluate sensors as
functions of the plant state at the sample times, so no generator state has to be carried in
the Context and re-evaluating an output (Drake does, for caching and for each consumer) gives
bit-identical numbers. Same seed -> same results; another seed -> other results.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import gsw  # noqa: F401  (TEOS-10 pressure <-> height, gravity from latitude)
import numpy as np

from .config import check
from .errors import InputError

TWO_PI = 2.0 * math.pi
PA_PER_BAR = 1.0e5
PA_PER_DBAR = 1.0e4

# Stream identifiers keep the noise of different quantities of one sensor independent.
STREAM_PRESSURE, STREAM_ATTITUDE, STREAM_COMPASS, STREAM_GPS, STREAM_GPS_TTFF, STREAM_USBL, \
    STREAM_DVL_VELOCITY, STREAM_DVL_RANGE = range(1, 9)


def wrap_2pi(a: float) -> float:
    """Angle in [0, 2 pi)."""
    a = math.fmod(a, TWO_PI)
    if a < 0.0:
        a += TWO_PI
    return 0.0 if a >= TWO_PI else a


def wrap_pi(a: float) -> float:
    """Angle in [-pi, pi)."""
    return wrap_2pi(a + math.pi) - math.pi


def quantize(x: float, resolution: float) -> float:
    return round(x / resolution) * resolution if resolution > 0.0 else x


def sample_index(t: float, period: float) -> int:
    """Index of the sample period containing t; robust to t = k * period rounding."""
    return int(math.floor(t / period + 1e-9))


_M64 = 0xFFFFFFFFFFFFFFFF


def _splitmix64(x: int) -> int:
    x = (x + 0x9E3779B97F4A7C15) & _M64
    x = ((x ^ (x >> 30)) * 0xBF58476D1CE4E5B9) & _M64
    x = ((x ^ (x >> 27)) * 0x94D049BB133111EB) & _M64
    return x ^ (x >> 31)


_U64 = np.uint64
_sqrt, _log, _cos, _sin = math.sqrt, math.log, math.cos, math.sin


def _splitmix64_u64(x: np.ndarray) -> np.ndarray:
    """_splitmix64 on a uint64 array (numpy uint64 arithmetic wraps modulo 2**64, which is
    what the masks do in the scalar version, so the results are the same integers)."""
    x = x + _U64(0x9E3779B97F4A7C15)
    x = (x ^ (x >> _U64(30))) * _U64(0xBF58476D1CE4E5B9)
    x = (x ^ (x >> _U64(27))) * _U64(0x94D049BB133111EB)
    return x ^ (x >> _U64(31))


class NoiseStream:
    """Standard normals as a pure function of (seed, stream, k): a counter-based generator
    (SplitMix64 hash of the counter, Box-Muller), so there is no generator state to carry in
    the Context, any sample can be recomputed exactly, and the numbers do not depend on the
    numpy version.

    Costs ~2 us per sample (numpy's default_rng([seed, stream, k]) costs ~10-20 us to build),
    and memoizes the last sample index, because one Drake tick evaluates each output several
    times (before and after updates, several consumers). A sensor read every tick asks for
    k, k + 1, ...: then the integer hashing of the next ``BLOCK`` samples is done at once on
    uint64 arrays (the same integers), and each sample only pays the Box-Muller step, in
    Python's math (numpy's transcendental functions may differ in the last bit).
    """

    BLOCK = 256
    __slots__ = ("seed", "stream", "n", "_key", "_k", "_z", "_k0", "_u1", "_u2")

    def __init__(self, seed: int, stream: int, n: int):
        if seed < 0:
            raise InputError(f"seed must be >= 0, got {seed}", field="seed")
        self.seed, self.stream, self.n = int(seed), int(stream), int(n)
        self._key = _splitmix64(_splitmix64(self.seed & _M64) ^ (self.stream * 0x632BE59BD9B4E019
                                                                 & _M64))
        self._k = None
        self._z = None
        self._k0 = None                 # first sample index of the precomputed block
        self._u1 = None                 # per sample of the block: the u1 of each pair
        self._u2 = None                 # and the u2

    def normals(self, k: int) -> tuple:
        if k == self._k:
            return self._z
        j = k - self._k0 if self._k0 is not None else -1
        if 0 <= j < self.BLOCK:
            u1s, u2s = self._u1[j], self._u2[j]
        elif self._k is not None and k == self._k + 1 and 0 <= k < 2 ** 63 - self.BLOCK:
            self._uniform_block(k)
            u1s, u2s = self._u1[0], self._u2[0]
        else:                           # random access: one sample, no block
            self._k = k
            self._z = self._normals_one(k)
            return self._z
        # Box-Muller as in _normals_one (same operations on the same numbers); a single
        # normal does not compute the sine it would drop
        if self.n == 1:
            z = (_sqrt(-2.0 * _log(u1s[0])) * _cos(TWO_PI * u2s[0]),)
        else:
            zl = []
            for u1, u2 in zip(u1s, u2s):
                r = _sqrt(-2.0 * _log(u1))
                a = TWO_PI * u2
                zl.append(r * _cos(a))
                zl.append(r * _sin(a))
            z = tuple(zl[:self.n])
        self._z = z
        self._k = k
        return z

    def _uniform_block(self, k0: int) -> None:
        m = (self.n + 1) // 2
        ks = np.arange(k0, k0 + self.BLOCK, dtype=np.uint64)
        base = _splitmix64_u64(_U64(self._key) ^ ks)
        h = _splitmix64_u64(base[:, None] + np.arange(2 * m, dtype=np.uint64)[None, :])
        u1 = ((h[:, 0::2] >> _U64(11)) + _U64(1)).astype(np.float64) * 2.0 ** -53   # exact
        u2 = (h[:, 1::2] >> _U64(11)).astype(np.float64) * 2.0 ** -53
        self._u1, self._u2 = u1.tolist(), u2.tolist()
        self._k0 = k0

    def _normals_one(self, k: int) -> tuple:
        """The definition, one sample (what the block path reproduces)."""
        base = _splitmix64(self._key ^ (k & _M64))
        z = []
        for i in range((self.n + 1) // 2):
            a = _splitmix64(base + 2 * i)
            b = _splitmix64(base + 2 * i + 1)
            u1 = ((a >> 11) + 1) * 2.0 ** -53          # (0, 1]
            u2 = (b >> 11) * 2.0 ** -53                # [0, 1)
            r = math.sqrt(-2.0 * math.log(u1))
            z.append(r * math.cos(TWO_PI * u2))
            z.append(r * math.sin(TWO_PI * u2))
        return tuple(z[:self.n])


def draw(seed: int, stream: int, k: int) -> np.random.Generator:
    """A generator for one event (e.g. the k-th surfacing's GPS acquisition time)."""
    return np.random.default_rng([int(seed), int(stream), int(k)])


# --------------------------------------------------------------------------------------------
# Pressure and depth
# --------------------------------------------------------------------------------------------

def gravity(lat_deg: float) -> float:
    """Gravity at the sea surface at latitude lat (TEOS-10 gsw.grav, m/s^2)."""
    return float(gsw.grav(lat_deg, 0.0))


def gauge_pressure_pa(depth_m: float, lat_deg: float, model: str = "teos10",
                      density_kg_m3: float = 1025.0) -> float:
    """True gauge (sea) pressure at ``depth_m`` below the surface.

    ``teos10``: gsw.p_from_z for the standard ocean at this latitude (compressibility and
    gravity included). ``hydrostatic``: rho g(lat) z with the given density, for fresh or
    brackish water where the standard ocean is wrong.
    """
    if model == "teos10":
        return float(gsw.p_from_z(-depth_m, lat_deg)) * PA_PER_DBAR
    if model == "hydrostatic":
        return density_kg_m3 * gravity(lat_deg) * depth_m
    raise InputError(f"unknown pressure model '{model}' (teos10 or hydrostatic)", field="model")


def depth_from_gauge_pressure(p_pa: float, lat_deg: float, model: str = "teos10",
                              density_kg_m3: float = 1025.0) -> float:
    """Exact inverse of :func:`gauge_pressure_pa` (true depth from pressure)."""
    if model == "teos10":
        return -float(gsw.z_from_p(p_pa / PA_PER_DBAR, lat_deg))
    if model == "hydrostatic":
        return p_pa / (density_kg_m3 * gravity(lat_deg))
    raise InputError(f"unknown pressure model '{model}' (teos10 or hydrostatic)", field="model")


class Teos10Table:
    """gsw.p_from_z at one latitude, tabulated every 10 m to 12 km and interpolated linearly.

    gsw.p_from_z inverts z_from_p iteratively and costs ~200 us per scalar call, too much at
    every sensor evaluation. The pressure-depth curve is so nearly linear (d2p/dz2 = g
    drho/dz ~ 0.05 Pa/m^2) that linear interpolation over 10 m is off by < 1 Pa (0.1 mm).
    """

    STEP_M = 10.0

    def __init__(self, lat_deg: float, max_depth_m: float = 12000.0):
        self.lat = float(lat_deg)
        z = np.arange(0.0, max_depth_m + self.STEP_M, self.STEP_M)
        self._p = (gsw.p_from_z(-z, self.lat) * PA_PER_DBAR).tolist()
        self._n = len(self._p) - 1

    def pressure_pa(self, depth_m: float) -> float:
        x = depth_m / self.STEP_M
        i = int(x)
        if i >= self._n or i < 0:
            return gauge_pressure_pa(depth_m, self.lat)
        p0 = self._p[i]
        return p0 + (self._p[i + 1] - p0) * (x - i)


def glider_depth_m(p_pa: float, bar_per_meter: float = 0.1) -> float:
    """The glider's own m_depth = m_pressure / u_bar_per_meter, clipped at 0 (slocum.md 14.2)."""
    d = p_pa / PA_PER_BAR / bar_per_meter
    return d if d > 0.0 else 0.0


@dataclass
class PressureSensorConfig:
    model: str = field(default="teos10", metadata=check(choices=("teos10", "hydrostatic")))
    density_kg_m3: float = field(default=1025.0, metadata=check(
        gt=900.0, lt=1100.0, doc="hydrostatic model when no density input is connected"))
    bar_per_meter: float = field(default=0.1, metadata=check(gt=0, doc="u_bar_per_meter"))
    sigma_bar: float = field(default=0.002, metadata=check(min=0))
    resolution_bar: float = field(default=0.0001, metadata=check(min=0))
    sample_period_s: float = field(default=4.0, metadata=check(
        gt=0, doc="noise is drawn once per sample period (aligned with u_cycle_time)"))
    seed: int = field(default=1, metadata=check(min=0))


def measure_pressure(cfg: PressureSensorConfig, depth_m: float, lat_deg: float,
                     density_kg_m3: float, z: float, table: Teos10Table | None = None
                     ) -> tuple[float, float]:
    """(m_pressure Pa, m_depth m) for true depth, given one standard normal ``z``
    (``table``: a Teos10Table for this latitude, to make the TEOS-10 model cheap)."""
    d = max(depth_m, 0.0)
    if table is not None and cfg.model == "teos10":
        p = table.pressure_pa(d)
    else:
        p = gauge_pressure_pa(d, lat_deg, cfg.model, density_kg_m3)
    p = quantize(p + cfg.sigma_bar * PA_PER_BAR * z, cfg.resolution_bar * PA_PER_BAR)
    return p, glider_depth_m(p, cfg.bar_per_meter)


# --------------------------------------------------------------------------------------------
# Attitude (IMU) and compass
# --------------------------------------------------------------------------------------------

@dataclass
class ImuConfig:
    sigma_attitude_rad: float = field(default=math.radians(0.1), metadata=check(min=0))
    bias_roll_rad: float = 0.0
    bias_pitch_rad: float = 0.0
    bias_heading_rad: float = 0.0
    sigma_rate_rad_s: float = field(default=math.radians(0.05), metadata=check(min=0))
    bias_rate_rad_s: tuple[float, float, float] = (0.0, 0.0, 0.0)
    sample_period_s: float = field(default=4.0, metadata=check(gt=0))
    seed: int = field(default=2, metadata=check(min=0))


def measure_attitude(cfg: ImuConfig, phi, theta, psi, p, q, r, z) -> tuple:
    """(roll, pitch, true heading in [0, 2pi), p, q, r) with bias and noise (z: 6 normals)."""
    s, sr = cfg.sigma_attitude_rad, cfg.sigma_rate_rad_s
    b = cfg.bias_rate_rad_s
    return (phi + cfg.bias_roll_rad + s * z[0],
            theta + cfg.bias_pitch_rad + s * z[1],
            wrap_2pi(psi + cfg.bias_heading_rad + s * z[2]),
            p + b[0] + sr * z[3], q + b[1] + sr * z[4], r + b[2] + sr * z[5])


@dataclass
class CompassConfig:
    declination_deg: float = field(default=0.0, metadata=check(
        min=-180, max=180, doc="magnetic declination D, east-positive; m_gps_mag_var = -D"))
    declination_model: str = field(default="fixed", metadata=check(
        choices=("fixed", "wmm"), doc="wmm: D from the World Magnetic Model at the mission "
                                      "origin and start date (replaces declination_deg)"))
    sigma_rad: float = field(default=math.radians(0.5), metadata=check(min=0))
    # Deviation a1 sin psi + b1 cos psi + a2 sin 2psi + b2 cos 2psi (rad), default none.
    deviation_rad: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)
    sample_period_s: float = field(default=4.0, metadata=check(gt=0))
    seed: int = field(default=3, metadata=check(min=0))

    @property
    def mag_var_rad(self) -> float:
        """The glider's m_gps_mag_var (magnetic = true + mag_var)."""
        return -math.radians(self.declination_deg)


def wmm_declination_deg(lat_deg: float, lon_deg: float, when) -> float:
    """Declination (deg, east-positive) from the World Magnetic Model (pygeomag, WMM2025 and
    earlier coefficient sets shipped with it) at sea level, for a ``datetime`` (UTC).

    One value per mission: D changes by ~0.1 deg/year and by a fraction of a degree over a
    glider's 100 km, well inside the compass's own error, and the glider's m_gps_mag_var is
    also a single value from its last fix.
    """
    from pygeomag import GeoMag, decimal_year_from_date
    year = decimal_year_from_date(when)
    for model in ("WMM_2025", "WMM_2020", "WMM_2015v2", "WMM_2010"):
        gm = GeoMag(coefficients_file=f"wmm/{model}.COF")
        if gm.life_span[0] <= year <= gm.life_span[1]:
            return float(gm.calculate(glat=lat_deg, glon=lon_deg, alt=0.0, time=year).d)
    raise InputError(f"no World Magnetic Model covers {when:%Y-%m-%d}; give declination_deg",
                     field="declination_model")


def resolve_declination(cfg: CompassConfig, lat_deg: float, lon_deg: float, when=None
                        ) -> CompassConfig:
    """The config with a numeric declination (evaluates the WMM when asked for)."""
    if cfg.declination_model == "fixed":
        return cfg
    if when is None:
        raise InputError("declination_model wmm needs the mission start date",
                         field="declination_model")
    import dataclasses
    return dataclasses.replace(cfg, declination_deg=wmm_declination_deg(lat_deg, lon_deg, when),
                               declination_model="fixed")


def magnetic_heading(cfg: CompassConfig, psi_true: float, z: float = 0.0) -> float:
    """m_heading = wrap(psi - D + deviation(psi) + noise) (environment.md 8.2)."""
    a1, b1, a2, b2 = cfg.deviation_rad
    dev = a1 * math.sin(psi_true) + b1 * math.cos(psi_true) \
        + a2 * math.sin(2 * psi_true) + b2 * math.cos(2 * psi_true)
    return wrap_2pi(psi_true - math.radians(cfg.declination_deg) + dev + cfg.sigma_rad * z)


# --------------------------------------------------------------------------------------------
# GPS: fixes only with the antenna out of the water, after an acquisition delay
# --------------------------------------------------------------------------------------------

@dataclass
class GpsConfig:
    max_depth_m: float = field(default=0.5, metadata=check(
        min=0, doc="antenna out of the water when the plant depth is at most this"))
    time_to_first_fix_s: float = field(default=45.0, metadata=check(min=0))
    ttff_log_sigma: float = field(default=0.0, metadata=check(
        min=0, doc="> 0: TTFF per surfacing log-normal around time_to_first_fix_s"))
    ttff_min_s: float = field(default=20.0, metadata=check(min=0))
    ttff_max_s: float = field(default=120.0, metadata=check(min=0))
    sigma_m: float = field(default=2.5, metadata=check(min=0, doc="horizontal noise per axis"))
    correlation_time_s: float = field(default=300.0, metadata=check(
        min=0, doc="first-order Gauss-Markov error; 0 = white. Receiver errors (atmosphere, "
                   "ephemeris, multipath) vary over minutes, so fixes a minute apart share "
                   "most of their error, which is what the post-fix drift correction sees"))
    check_period_s: float = field(default=4.0, metadata=check(
        gt=0, doc="how often the antenna is checked / a fix is taken (u_cycle_time)"))
    seed: int = field(default=4, metadata=check(min=0))

    def validate(self):
        if self.ttff_max_s < self.ttff_min_s:
            raise InputError("ttff_max_s must be >= ttff_min_s", field="ttff_max_s")


def time_to_first_fix(cfg: GpsConfig, surfacing: int) -> float:
    """Acquisition delay of the ``surfacing``-th surface interval (seeded, reproducible)."""
    if cfg.ttff_log_sigma <= 0.0:
        return cfg.time_to_first_fix_s
    z = draw(cfg.seed, STREAM_GPS_TTFF, surfacing).standard_normal()
    t = cfg.time_to_first_fix_s * math.exp(cfg.ttff_log_sigma * z)
    return min(max(t, cfg.ttff_min_s), cfg.ttff_max_s)


# GPS acquisition state (a plain float vector so Drake can hold it as discrete state).
G_T_PREV, G_DEPTH_PREV, G_SURFACE_SINCE, G_N_SURFACINGS, G_TTFF = range(5)
G_LAST_TIME, G_LAST_LAT, G_LAST_LON, G_LAST_N, G_LAST_E, G_VALID = range(5, 11)
G_ERR_N, G_ERR_E, G_ERR_TIME = range(11, 14)
GPS_STATE_SIZE = 14


def gps_initial_state(depth_m: float = 0.0, t: float = 0.0) -> np.ndarray:
    s = np.full(GPS_STATE_SIZE, np.nan)
    s[G_T_PREV], s[G_DEPTH_PREV] = t, depth_m
    s[G_N_SURFACINGS], s[G_VALID] = -1.0, 0.0
    s[G_ERR_N] = s[G_ERR_E] = 0.0
    s[G_ERR_TIME] = -np.inf
    return s


def gps_advance(cfg: GpsConfig, s: np.ndarray, t: float, depth_m: float):
    """Advance the acquisition logic to time t for true plant depth ``depth_m``.

    Returns (new_state, fix_due): fix_due is True when a fix is taken at t. The time the
    antenna broke the surface is interpolated between samples, so the fix comes within one
    check period after surface-time + TTFF rather than quantised to the start of a period.
    Dipping below the threshold at a sample resets the acquisition. Idempotent at fixed t
    (Drake evaluates the output before and after the discrete update at the same time).
    """
    s = s.tolist()          # Python floats inside (see navigation.nav_advance)
    fix_due = gps_step(cfg, s, t, depth_m)
    return np.array(s), fix_due


def gps_step(cfg: GpsConfig, s: list, t: float, depth_m: float) -> bool:
    """:func:`gps_advance` on a list of Python floats, in place; returns fix_due."""
    t_prev, d_prev = s[G_T_PREV], s[G_DEPTH_PREV]
    up = depth_m <= cfg.max_depth_m
    if not up:
        s[G_SURFACE_SINCE] = np.nan
    elif math.isnan(s[G_SURFACE_SINCE]):
        if d_prev > cfg.max_depth_m and t > t_prev:
            t_up = t_prev + (t - t_prev) * (d_prev - cfg.max_depth_m) / (d_prev - depth_m)
        else:
            t_up = t  # first sample (mission start at the surface)
        s[G_SURFACE_SINCE] = t_up
        s[G_N_SURFACINGS] += 1.0
        s[G_TTFF] = time_to_first_fix(cfg, int(s[G_N_SURFACINGS]))
    s[G_T_PREV], s[G_DEPTH_PREV] = t, depth_m
    fix_due = bool(up and t >= s[G_SURFACE_SINCE] + s[G_TTFF] - 1e-9)
    s[G_VALID] = 1.0 if fix_due else 0.0
    return fix_due


def gps_take_fix(cfg: GpsConfig, s: np.ndarray, t: float, north: float, east: float,
                 z, frame) -> np.ndarray:
    """Record a fix at t: true (north, east) plus the Gauss-Markov error advanced with the
    innovations ``z`` (2 normals), and its lat/lon through the mission's geodetic frame
    (``augdrake.geo.LocalFrame``). Exact discretisation, so any fix spacing is correct."""
    dt = t - s[G_ERR_TIME]
    if cfg.correlation_time_s > 0.0 and math.isfinite(dt):
        phi = math.exp(-dt / cfg.correlation_time_s)
    else:
        phi = 0.0
    q = cfg.sigma_m * math.sqrt(max(1.0 - phi * phi, 0.0))
    s[G_ERR_N] = phi * s[G_ERR_N] + q * z[0]
    s[G_ERR_E] = phi * s[G_ERR_E] + q * z[1]
    s[G_ERR_TIME] = t
    n = north + s[G_ERR_N]
    e = east + s[G_ERR_E]
    lat, lon = frame.to_latlon(n, e)
    s[G_LAST_TIME], s[G_LAST_LAT], s[G_LAST_LON] = t, float(lat), float(lon)
    s[G_LAST_N], s[G_LAST_E], s[G_VALID] = n, e, 1.0
    return s


# --------------------------------------------------------------------------------------------
# USBL
# --------------------------------------------------------------------------------------------

@dataclass
class UsblConfig:
    period_s: float = field(default=8.0, metadata=check(gt=0, doc="ping interval"))
    max_range_m: float = field(default=3000.0, metadata=check(gt=0))
    sigma_range_m: float = field(default=0.5, metadata=check(min=0))
    sigma_range_frac: float = field(default=0.002, metadata=check(min=0, doc="of slant range"))
    sigma_bearing_rad: float = field(default=math.radians(0.5), metadata=check(min=0))
    sigma_depth_m: float = field(default=0.1, metadata=check(min=0))
    dropout_prob: float = field(default=0.0, metadata=check(min=0, max=1))
    transceiver_ned: tuple[float, float, float] = (0.0, 0.0, 1.0)
    sound_speed_m_s: float = field(default=1500.0, metadata=check(gt=0))
    seed: int = field(default=6, metadata=check(min=0))


# USBL measurement layout.
U_VALID, U_RANGE, U_BEARING, U_DEPTH, U_NORTH, U_EAST, U_TIME = range(7)
USBL_SIZE = 7


def usbl_measure(cfg: UsblConfig, vehicle_ned, transceiver_ned, t: float, k: int) -> np.ndarray:
    """Slant range, true bearing (from the transceiver, clockwise from north) and depth of the
    vehicle with range-dependent noise; the implied north/east fix; invalid beyond range."""
    out = np.full(USBL_SIZE, np.nan)
    out[U_TIME] = t
    dn = vehicle_ned[0] - transceiver_ned[0]
    de = vehicle_ned[1] - transceiver_ned[1]
    dd = vehicle_ned[2] - transceiver_ned[2]
    rng = math.sqrt(dn * dn + de * de + dd * dd)
    g = draw(cfg.seed, STREAM_USBL, k)
    z = g.standard_normal(3)
    if rng > cfg.max_range_m or g.random() < cfg.dropout_prob:
        out[U_VALID] = 0.0
        return out
    r = max(rng + (cfg.sigma_range_m + cfg.sigma_range_frac * rng) * z[0], 0.0)
    brg = wrap_2pi(math.atan2(de, dn) + cfg.sigma_bearing_rad * z[1])
    depth = vehicle_ned[2] + cfg.sigma_depth_m * z[2]
    h = math.sqrt(max(r * r - (depth - transceiver_ned[2]) ** 2, 0.0))
    out[U_VALID], out[U_RANGE], out[U_BEARING], out[U_DEPTH] = 1.0, r, brg, depth
    out[U_NORTH] = transceiver_ned[0] + h * math.cos(brg)
    out[U_EAST] = transceiver_ned[1] + h * math.sin(brg)
    return out


# --------------------------------------------------------------------------------------------
# Energy: battery charge and voltage from actuator work, thruster power and hotel loads
# --------------------------------------------------------------------------------------------

@dataclass
class EnergyConfig:
    capacity_ah: float = field(default=150.0, metadata=check(gt=0, doc="usable charge"))
    voltage_full_v: float = field(default=15.0, metadata=check(gt=0))
    voltage_empty_v: float = field(default=10.0, metadata=check(gt=0))
    internal_resistance_ohm: float = field(default=0.1, metadata=check(min=0))
    pump_efficiency: float = field(default=0.3, metadata=check(
        gt=0, max=1, doc="hydraulic work p dV (pumping out) / electrical energy"))
    pump_energy_per_m3_j: float = field(default=2.0e5, metadata=check(
        min=0, doc="pressure-independent pump cost per m^3 moved either way"))
    battery_motor_energy_per_m_j: float = field(default=200.0, metadata=check(min=0))
    fin_energy_per_rad_j: float = field(default=2.0, metadata=check(min=0))
    hotel_power_w: float = field(default=0.6, metadata=check(min=0, doc="flight computer etc."))
    sensor_power_w: dict[str, float] = field(default_factory=lambda: {
        "pressure": 0.05, "attitude": 0.1, "compass": 0.05, "gps": 0.6})
    update_period_s: float = field(default=4.0, metadata=check(gt=0))

    def validate(self):
        if self.voltage_empty_v >= self.voltage_full_v:
            raise InputError("voltage_empty_v must be < voltage_full_v", field="voltage_empty_v")
        for k, v in self.sensor_power_w.items():
            if not (v >= 0.0 and math.isfinite(v)):
                raise InputError(f"must be a finite number >= 0, got {v}",
                                 field=f"sensor_power_w.{k}")


# Energy state layout.
E_T_PREV, E_BALLAST_PREV, E_BATTERY_PREV, E_FIN_PREV, E_ENERGY_J, E_CHARGE_AH, E_POWER_W = \
    range(7)
ENERGY_STATE_SIZE = 7


def energy_initial_state(ballast_m3=0.0, battery_m=0.0, fin_rad=0.0, t=0.0) -> np.ndarray:
    return np.array([t, ballast_m3, battery_m, fin_rad, 0.0, 0.0, 0.0])


def energy_advance(cfg: EnergyConfig, s: np.ndarray, t: float, ballast_m3: float,
                   battery_m: float, fin_rad: float, ambient_pa: float,
                   thruster_w: float) -> np.ndarray:
    """Charge drawn from the battery since the previous sample.

    Pumping water/oil *out* (ballast V_b decreasing, + heavier) works against the ambient
    pressure: p |dV| / efficiency; moving it in is pressure-assisted and costs only the
    pressure-independent term. Battery and fin motors cost energy per distance moved; the
    thruster and hotel loads are powers held over the sample interval.
    """
    s = s.tolist()          # Python floats inside (see navigation.nav_advance)
    energy_step(cfg, s, t, ballast_m3, battery_m, fin_rad, ambient_pa, thruster_w)
    return np.array(s)


def energy_step(cfg: EnergyConfig, s: list, t: float, ballast_m3: float, battery_m: float,
                fin_rad: float, ambient_pa: float, thruster_w: float) -> None:
    """:func:`energy_advance` on a list of Python floats, in place."""
    dt = t - s[E_T_PREV]
    if dt <= 0.0:
        return
    dv = ballast_m3 - s[E_BALLAST_PREV]
    e = abs(dv) * cfg.pump_energy_per_m3_j
    if dv < 0.0:
        e += max(ambient_pa, 0.0) * (-dv) / cfg.pump_efficiency
    e += abs(battery_m - s[E_BATTERY_PREV]) * cfg.battery_motor_energy_per_m_j
    e += abs(fin_rad - s[E_FIN_PREV]) * cfg.fin_energy_per_rad_j
    e += (max(thruster_w, 0.0) + cfg.hotel_power_w + sum(cfg.sensor_power_w.values())) * dt
    v = battery_voltage(cfg, s[E_CHARGE_AH], 0.0)
    s[E_ENERGY_J] += e
    s[E_CHARGE_AH] += e / v / 3600.0
    s[E_POWER_W] = e / dt
    s[E_T_PREV], s[E_BALLAST_PREV], s[E_BATTERY_PREV], s[E_FIN_PREV] = \
        t, ballast_m3, battery_m, fin_rad


def battery_voltage(cfg: EnergyConfig, charge_used_ah: float, power_w: float) -> float:
    """Terminal voltage: linear open-circuit discharge curve minus the I R drop (m_battery)."""
    frac = min(max(charge_used_ah / cfg.capacity_ah, 0.0), 1.0)
    v_oc = cfg.voltage_full_v - (cfg.voltage_full_v - cfg.voltage_empty_v) * frac
    current = power_w / v_oc
    return v_oc - current * cfg.internal_resistance_ohm
