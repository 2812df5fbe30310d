"""Ocean-current fields: composable layers summed into one field (spec environment §2).

    v(t, x) = sum_k gain_k(t) * layer_k(t, x)

Layers: ``uniform``, ``profile`` (depth-stratified table, CSV / legacy CSV / inline),
``tide_events`` (NOAA max/slack table), ``tide_harmonic`` (constituents or a subordinate
station), ``gridded`` (NetCDF ocean model: ROMS/CROCO, z-level grids, FVCOM) and ``gauss_markov`` (seeded first-order Gauss-Markov variability). Every layer is
a pure function of time and position, ``velocity_ned(t, n, e, d) -> (vn, ve, vd)`` with t in
seconds since the scenario epoch, so the Drake system wrapping it has no state and a Simulator
reset or a re-evaluation at an earlier time returns the same numbers. A layer's gain follows a
schedule (switch on/off or scale at given times, optionally ramped), also editable from Python
while a run is paused (:meth:`CurrentField.set_gain`).

Usable without Drake: ``make_current_source(cfg, frame, start_utc)``.
"""

from __future__ import annotations

import math
from bisect import bisect_right
import dataclasses
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Literal, Optional

import numpy as np

from .. import config as _config
from ..config import check
from ..errors import InputError
from . import profiles, tidal

_D2R = math.pi / 180.0

# --------------------------------------------------------------------------------------------
# configuration


@dataclass
class RatioConfig:
    """Depth ratio that scales a tide layer: inline table or a file (never a column of some
    other table). ``format: legacy`` reads the North column of an earlier-simulator file."""
    depth_m: Optional[list[float]] = None
    value: Optional[list[float]] = None
    file: Optional[Path] = None
    format: Literal["csv", "legacy"] = "csv"

    def validate(self):
        if (self.file is None) == (self.depth_m is None):
            raise InputError("give either file or depth_m/value", field="file")
        if self.depth_m is not None and (self.value is None or len(self.value) != len(self.depth_m)):
            raise InputError("value must have one entry per depth_m", field="value")


@dataclass
class ScheduleStep:
    """From ``t_s`` (seconds since the scenario epoch) or ``time_utc`` on, the layer's gain is
    ``gain`` (0 = off), reached linearly over ``ramp_s``."""
    gain: float
    t_s: Optional[float] = None
    time_utc: Optional[str] = None
    ramp_s: float = field(default=0.0, metadata=check(min=0))

    def validate(self):
        if (self.t_s is None) == (self.time_utc is None):
            raise InputError("give t_s or time_utc", field="t_s")


_TYPE_FIELDS = {
    "uniform": {"speed_mps", "toward_deg", "north_mps", "east_mps", "up_mps"},
    "profile": {"file", "format", "depth_m", "east_mps", "north_mps", "up_mps", "below",
                "interp"},
    "tide_events": {"file", "flood_toward_deg", "ebb_toward_deg", "shape", "extrapolate", "ratio"},
    "tide_harmonic": {"file", "station", "nodal", "flood_toward_deg", "ebb_toward_deg", "ratio",
                      "shape", "horizon_days"},
    "gridded": {"file", "grid_file", "time_origin_utc", "outside", "cache_mb", "chunk"},
    "gauss_markov": {"tau_s", "sigma_mps", "mu_mps", "seed", "shared", "knot_s", "start"},
}
_COMMON = {"type", "name", "schedule"}


@dataclass
class LayerConfig:
    """One current layer; which keys apply depends on ``type`` (others are rejected)."""
    type: Literal["uniform", "profile", "tide_events", "tide_harmonic", "gridded", "gauss_markov"]
    name: str = ""
    schedule: list[ScheduleStep] = field(default_factory=list)
    # uniform
    speed_mps: Optional[float] = None
    toward_deg: Optional[float] = None
    north_mps: Optional[float | list[Optional[float]]] = None
    east_mps: Optional[float | list[Optional[float]]] = None
    up_mps: Optional[float | list[Optional[float]]] = None
    # profile / file-based
    file: Optional[Path] = None
    format: Literal["csv", "legacy"] = "csv"
    depth_m: Optional[list[float]] = None
    below: Literal["hold", "zero", "error"] = "hold"
    interp: Literal["linear", "pchip"] = "linear"  # in depth
    # tides
    flood_toward_deg: Optional[float] = None
    ebb_toward_deg: Optional[float] = None
    shape: Literal["cosine", "pchip"] = "cosine"
    extrapolate: Literal["error", "zero"] = "error"
    station: Optional[str] = None
    nodal: Literal["auto", "file", "computed"] = "auto"
    # subordinate stations: reference events are predicted this far past the start
    horizon_days: float = field(default=60.0, metadata=check(gt=0))
    ratio: Optional[RatioConfig] = None
    # gridded
    grid_file: Optional[Path] = None
    time_origin_utc: Optional[str] = None
    outside: Literal["error", "hold"] = "error"
    cache_mb: float = field(default=256.0, metadata=check(gt=0))
    chunk: int = field(default=32, metadata=check(min=4))
    # Gauss-Markov
    tau_s: Optional[float] = field(default=None, metadata=check(gt=0))
    sigma_mps: Optional[list[float]] = None
    mu_mps: Optional[list[float]] = None
    seed: Optional[int] = None
    shared: bool = False
    knot_s: Optional[float] = field(default=None, metadata=check(gt=0))
    start: Literal["stationary", "mean"] = "stationary"

    def validate(self):
        allowed = _TYPE_FIELDS[self.type] | _COMMON
        defaults = LayerConfig.__dataclass_fields__
        for f in fields(self):
            if f.name in allowed:
                continue
            d = defaults[f.name]
            default = d.default_factory() if d.default_factory is not dataclasses.MISSING \
                else d.default
            if getattr(self, f.name) != default:
                raise InputError(f"not a key of a {self.type} layer (keys: "
                                 f"{', '.join(sorted(_TYPE_FIELDS[self.type]))})", field=f.name)
        t = self.type
        if t == "uniform":
            polar = self.speed_mps is not None or self.toward_deg is not None
            comp = any(x is not None for x in (self.north_mps, self.east_mps, self.up_mps))
            if polar == comp or (polar and (self.speed_mps is None or self.toward_deg is None)):
                raise InputError("give speed_mps and toward_deg, or north_mps/east_mps[/up_mps]",
                                 field="speed_mps")
            for k in ("north_mps", "east_mps", "up_mps"):
                if isinstance(getattr(self, k), list):
                    raise InputError("uniform components are numbers", field=k)
        elif t == "profile":
            if (self.file is None) == (self.depth_m is None):
                raise InputError("give file, or inline depth_m/east_mps/north_mps", field="file")
            if self.depth_m is not None:
                for k in ("east_mps", "north_mps"):
                    if not isinstance(getattr(self, k), list):
                        raise InputError("inline profile needs a list", field=k)
        elif t in ("tide_events", "tide_harmonic", "gridded"):
            if self.file is None:
                raise InputError("missing required key", field="file")
            if t == "tide_events" and (self.flood_toward_deg is None or self.ebb_toward_deg is None):
                raise InputError("an event table needs flood_toward_deg and ebb_toward_deg",
                                 field="flood_toward_deg")
            if t == "tide_harmonic" and not self.station:
                raise InputError("missing required key", field="station")
        elif t == "gauss_markov":
            if self.tau_s is None or self.sigma_mps is None or self.seed is None:
                raise InputError("gauss_markov needs tau_s, sigma_mps and seed", field="tau_s")
            if len(self.sigma_mps) != 3 or min(self.sigma_mps) < 0:
                raise InputError("sigma_mps is [north, east, down] >= 0", field="sigma_mps")
            if self.mu_mps is not None and len(self.mu_mps) != 3:
                raise InputError("mu_mps is [north, east, down]", field="mu_mps")


@dataclass
class CurrentConfig:
    """``current:`` section of a scenario: the layers, summed.

    ``sample_period_s``: 0 = the vehicle's ocean system (systems/ocean.py VehicleOcean)
    evaluates the current at every derivative evaluation; > 0 = it samples and holds it with
    that period (spec §2).
    Default 0 because measured (benchmarks/currents.py, 1 h glide, stratified + tide) the
    direct path ran at ~1800x real time and a 10 s hold at ~1000x: every hold sample is a
    discrete event that ends an integrator step, and a lookup costs only 3-20 us."""
    layers: list[LayerConfig] = field(default_factory=list)
    sample_period_s: float = field(default=0.0, metadata=check(min=0))


def resolve_paths(cfg: CurrentConfig, base_dir: str | Path) -> CurrentConfig:
    """Relative file paths are relative to the YAML file that names them."""
    base = Path(base_dir)
    for layer in cfg.layers:
        for k in ("file", "grid_file"):
            p = getattr(layer, k)
            if p is not None and not Path(p).is_absolute():
                setattr(layer, k, base / p)
        if layer.ratio is not None and layer.ratio.file is not None \
                and not layer.ratio.file.is_absolute():
            layer.ratio.file = base / layer.ratio.file
    return cfg


def load_current_config(path: str | Path, section: str | None = None) -> CurrentConfig:
    """Load strictly and resolve file paths against the YAML file's folder."""
    cfg = _config.load(CurrentConfig, path, section=section)
    return resolve_paths(cfg, Path(path).parent)


# --------------------------------------------------------------------------------------------
# sources


class UniformCurrent:
    def __init__(self, vn: float, ve: float, vd: float = 0.0):
        self.v = (float(vn), float(ve), float(vd))

    def velocity_ned(self, t, n, e, d):
        return self.v


class TidalCurrent:
    """Major-axis speed u(t) -> NED vector with separate flood and ebb directions (spec §4.1),
    scaled by a depth ratio. ``signal.speed_major`` takes Unix seconds."""

    def __init__(self, signal, flood_deg: float, ebb_deg: float, epoch_unix: float, ratio=None,
                 *, span_hint: str = "", span_follows_epoch: bool = False):
        self.signal, self.epoch = signal, float(epoch_unix)
        # For the check before a run (check_time_coverage): what to tell a user whose run
        # leaves the signal's span, and whether that span was predicted from the epoch.
        self.span_hint, self.span_follows_epoch = span_hint, span_follows_epoch
        self.cf, self.sf = math.cos(flood_deg * _D2R), math.sin(flood_deg * _D2R)
        self.ce, self.se = math.cos(ebb_deg * _D2R), math.sin(ebb_deg * _D2R)
        self.ratio = ratio

    def speed_major(self, t):
        return self.signal.speed_major(self.epoch + t)

    def time_span_unix(self):
        span = getattr(self.signal, "time_span_unix", None)
        return span() if span is not None else None

    def gaps_unix(self):
        gaps = getattr(self.signal, "gaps_unix", None)
        return gaps() if gaps is not None else []

    def velocity_ned(self, t, n, e, d):
        u = self.signal.speed_major(self.epoch + t)
        if self.ratio is not None:
            u *= self.ratio(d)
        if u >= 0.0:
            return u * self.cf, u * self.sf, 0.0
        return -u * self.ce, -u * self.se, 0.0


class GaussMarkovCurrent:
    """First-order Gauss-Markov (Ornstein-Uhlenbeck) variability per NED component (spec §5).

    The process is sampled exactly at knots k*knot_s,
    ``x[k+1] = mu + phi (x[k] - mu) + sigma sqrt(1 - phi^2) eps[k]``, phi = exp(-knot_s/tau),
    and linearly interpolated between knots, so the value is a pure function of t: identical for
    any order of queries, across Simulator resets and for the same seed. eps for each block of
    knots comes from its own ``SeedSequence(seed, spawn_key=(stream, component, block))``, so a
    later retune cannot change earlier values and nothing depends on a global RNG. No clipping:
    the amplitude is set by sigma. (Interpolation lowers the variance between knots by at most
    (1 - phi)/2, 1 % at the default knot_s = tau/50.)"""

    BLOCK = 1024

    def __init__(self, tau_s, sigma, mu=(0.0, 0.0, 0.0), *, seed: int, stream: int = 0,
                 knot_s: float | None = None, start: str = "stationary"):
        self.seed, self.stream = int(seed), int(stream)
        self.knot = float(knot_s if knot_s else tau_s / 50.0)
        self.start = start
        self._segments = [(0, float(tau_s), tuple(map(float, sigma)), tuple(map(float, mu)))]
        self._x = np.zeros((0, 3))  # generated knots
        self._eps_cache = {}

    def _eps(self, comp, block):
        key = (comp, block)
        e = self._eps_cache.get(key)
        if e is None:
            ss = np.random.SeedSequence(self.seed, spawn_key=(self.stream, comp, block))
            e = np.random.default_rng(ss).standard_normal(self.BLOCK)
            if len(self._eps_cache) > 64:
                self._eps_cache.clear()
            self._eps_cache[key] = e
        return e

    def _params_at(self, k):
        seg = self._segments[0]
        for s in self._segments:
            if s[0] <= k:
                seg = s
        return seg

    def _extend(self, kmax):
        from scipy.signal import lfilter
        have = len(self._x)
        if have > kmax:
            return
        new_n = ((kmax + 1 + self.BLOCK - 1) // self.BLOCK) * self.BLOCK
        out = np.empty((new_n, 3))
        out[:have] = self._x
        k = have
        while k < new_n:
            _, tau, sigma, mu = self._params_at(k)
            # run to the next parameter change or the end
            nxt = min([s[0] for s in self._segments if s[0] > k] + [new_n])
            phi = math.exp(-self.knot / tau)
            for c in range(3):
                eps = np.concatenate([self._eps(c, b) for b in range(k // self.BLOCK,
                                                                     (nxt - 1) // self.BLOCK + 1)])
                off = k - (k // self.BLOCK) * self.BLOCK
                eps = eps[off: off + (nxt - k)]
                if k == 0:
                    x0 = mu[c] + (sigma[c] * eps[0] if self.start == "stationary" else 0.0)
                    out[0, c] = x0
                    if nxt > 1:
                        b = sigma[c] * math.sqrt(1.0 - phi * phi)
                        y, _ = lfilter([b], [1.0, -phi], eps[1:], zi=[phi * (x0 - mu[c])])
                        out[1:nxt, c] = mu[c] + y
                else:
                    prev = out[k - 1, c] - mu[c]
                    b = sigma[c] * math.sqrt(1.0 - phi * phi)
                    y, _ = lfilter([b], [1.0, -phi], eps, zi=[phi * prev])
                    out[k:nxt, c] = mu[c] + y
            k = nxt
        self._x = out

    def retune(self, t_s: float, *, tau_s=None, sigma_mps=None, mu_mps=None):
        """Change tau/sigma/mu from time t_s on (the state is kept, never reset)."""
        k = int(math.floor(t_s / self.knot)) + 1
        _, tau, sigma, mu = self._params_at(k)
        self._segments = [s for s in self._segments if s[0] < k]
        self._segments.append((k, float(tau_s or tau), tuple(sigma_mps or sigma),
                               tuple(mu_mps or mu)))
        self._x = self._x[:k]

    def knots(self, n: int) -> np.ndarray:
        """The first n exact samples (tests, statistics)."""
        self._extend(n - 1)
        return self._x[:n]

    def velocity_ned(self, t, n, e, d):
        if t < 0.0:
            raise ValueError("Gauss-Markov current queried before the epoch")
        s = t / self.knot
        k = int(s)
        if k + 1 >= len(self._x):
            self._extend(k + 1)
        w = s - k
        a, b = self._x[k], self._x[k + 1]
        return (a[0] + w * (b[0] - a[0]), a[1] + w * (b[1] - a[1]), a[2] + w * (b[2] - a[2]))


class Schedule:
    """Piecewise gain with optional linear ramps; ``gain(t)``. Steps sorted by time."""

    def __init__(self, steps=()):
        self.steps = []  # (t, gain, ramp)
        for t, g, r in steps:
            self.add(t, g, r)

    def add(self, t, gain, ramp_s=0.0):
        self.steps = [s for s in self.steps if s[0] != t]
        self.steps.append((float(t), float(gain), float(ramp_s)))
        self.steps.sort()

    def gain(self, t):
        st = self.steps
        if not st:
            return 1.0
        return self._at(bisect_right(st, (t, math.inf, math.inf)) - 1, t)

    def _at(self, k, t):
        if k < 0:
            return 1.0
        t0, g, r = self.steps[k]
        if r > 0.0 and t < t0 + r:
            prev = self._at(k - 1, t0)  # ramp from whatever the gain was when the step began
            return prev + (g - prev) * (t - t0) / r
        return g


@dataclass
class Layer:
    name: str
    source: object
    schedule: Schedule


class CurrentField:
    """Sum of layers, each with its schedule. ``velocity_ned(t, n, e, d)`` in NED m/s."""

    def __init__(self, layers: list[Layer]):
        self.layers = layers
        self._fast = all(not L.schedule.steps for L in layers)

    def layer(self, name) -> Layer:
        for L in self.layers:
            if L.name == name:
                return L
        raise KeyError(f"no current layer named {name!r} ({', '.join(L.name for L in self.layers)})")

    def set_gain(self, name, t_s, gain, ramp_s=0.0):
        """Switch a layer on (1) / off (0) or scale it from t_s on (Python API, consoles)."""
        self.layer(name).schedule.add(t_s, gain, ramp_s)
        self._fast = False

    def add_layer(self, name, source, *, on_at_s: float | None = None):
        sch = Schedule()
        if on_at_s is not None:
            sch.add(-math.inf, 0.0), sch.add(on_at_s, 1.0)
        self.layers.append(Layer(name, source, sch))
        self._fast = self._fast and not sch.steps

    def velocity_ned_array(self, t, n, e, d) -> np.ndarray:
        """Broadcast over arrays (plots, DVL water-track bins): shape (..., 3)."""
        t, n, e, d = np.broadcast_arrays(*(np.asarray(x, float) for x in (t, n, e, d)))
        out = np.empty(t.shape + (3,))
        for idx in np.ndindex(t.shape):
            out[idx] = self.velocity_ned(float(t[idx]), float(n[idx]), float(e[idx]),
                                         float(d[idx]))
        return out

    def velocity_ned(self, t, n, e, d):
        vn = ve = vd = 0.0
        if self._fast:
            for L in self.layers:
                a, b, c = L.source.velocity_ned(t, n, e, d)
                vn += a
                ve += b
                vd += c
            return vn, ve, vd
        for L in self.layers:
            g = L.schedule.gain(t)
            if g == 0.0:
                continue
            a, b, c = L.source.velocity_ned(t, n, e, d)
            vn += g * a
            ve += g * b
            vd += g * c
        return vn, ve, vd


# --------------------------------------------------------------------------------------------
# factory


def _ratio(rc: RatioConfig | None):
    if rc is None:
        return None
    if rc.file is not None:
        if rc.format == "legacy":
            return profiles.read_legacy_csv(rc.file, "ratio")
        return profiles.read_depth_value_csv(rc.file, "ratio")
    return profiles.DepthTable(rc.depth_m, rc.value, name="tide ratio")


def _station(path, station_id, nodal, shape, epoch, horizon_days):
    """A reference station (harmonic prediction) or a subordinate one (NOAA event offsets on
    its reference station's predicted events) -> (signal, flood_deg, ebb_deg)."""
    try:
        ref, sub = tidal.load_station(path, station_id, nodal)
    except tidal.UnknownStation as e:
        raise InputError(f"{e.message} in {path}", field="station") from None
    if sub is None:
        return ref, ref.flood_deg, ref.ebb_deg
    t0, t1 = epoch - 86400.0, epoch + horizon_days * 86400.0
    sig = tidal.EventTide(sub.events(ref, t0, t1), shape=shape,
                          source=f"{path} ({station_id} from {sub.reference}, "
                                 f"horizon_days {horizon_days:g})")
    return sig, sub.flood_deg, sub.ebb_deg


def _make_layer(lc: LayerConfig, frame, epoch: float, stream: int):
    t = lc.type
    if t == "uniform":
        if lc.speed_mps is not None:
            a = lc.toward_deg * _D2R
            return UniformCurrent(lc.speed_mps * math.cos(a), lc.speed_mps * math.sin(a), 0.0)
        return UniformCurrent(lc.north_mps or 0.0, lc.east_mps or 0.0, -(lc.up_mps or 0.0))
    if t == "profile":
        if lc.file is not None:
            if lc.format == "legacy":
                return profiles.read_legacy_csv(lc.file, "velocity", interp=lc.interp)
            return profiles.read_profile_csv(lc.file, epoch_unix=epoch, below=lc.below,
                                             interp=lc.interp)
        return profiles.profile_from_lists(lc.depth_m, lc.east_mps, lc.north_mps, lc.up_mps,
                                           below=lc.below, interp=lc.interp)
    if t == "tide_events":
        ev = tidal.read_event_table(lc.file)
        sig = tidal.EventTide(ev, shape=lc.shape, extrapolate=lc.extrapolate, source=str(lc.file))
        if lc.extrapolate == "error":
            sig.speed_major(epoch)  # fail at build time if the start is outside the table
        return TidalCurrent(sig, lc.flood_toward_deg, lc.ebb_toward_deg, epoch, _ratio(lc.ratio),
                            span_hint="or give the layer extrapolate: zero (no tide outside "
                                      "the table)")
    if t == "tide_harmonic":
        sig, fl0, eb0 = _station(lc.file, lc.station, lc.nodal, lc.shape, epoch,
                                 lc.horizon_days)
        fl = lc.flood_toward_deg if lc.flood_toward_deg is not None else fl0
        eb = lc.ebb_toward_deg if lc.ebb_toward_deg is not None else eb0
        if fl is None:
            raise InputError(f"station {lc.station} has no flood direction; give "
                             "flood_toward_deg", field="flood_toward_deg")
        if eb is None:
            eb = fl + 180.0
        if isinstance(sig, tidal.HarmonicStation):    # years of its tables, if it needs them
            return TidalCurrent(sig, fl, eb, epoch, _ratio(lc.ratio), span_hint=sig.span_hint)
        # A subordinate station's events are predicted from the epoch on: a run built at
        # another start has its own window, horizon_days long (batch checks use this).
        return TidalCurrent(sig, fl, eb, epoch, _ratio(lc.ratio),
                            span_hint="or raise the layer's horizon_days", span_follows_epoch=True)
    if t == "gridded":
        from .gridded import GriddedCurrent, _open
        probe = _open(lc.file)
        unstructured = "nv" in probe.variables and "siglay" in probe.variables
        probe.close()
        if unstructured:
            from .fvcom import FvcomCurrent
            return FvcomCurrent(lc.file, frame, epoch, time_origin_utc=lc.time_origin_utc,
                                outside=lc.outside, cache_mb=lc.cache_mb)
        return GriddedCurrent(lc.file, frame, epoch, grid_file=lc.grid_file,
                              time_origin_utc=lc.time_origin_utc, outside=lc.outside,
                              cache_mb=lc.cache_mb, chunk=lc.chunk)
    if t == "gauss_markov":
        return GaussMarkovCurrent(lc.tau_s, lc.sigma_mps, lc.mu_mps or (0.0, 0.0, 0.0),
                                  seed=lc.seed, stream=0 if lc.shared else stream,
                                  knot_s=lc.knot_s, start=lc.start)
    raise AssertionError(t)


def make_current_source(cfg: CurrentConfig, frame, start_utc, *, stream: int = 0) -> CurrentField:
    """Build the current field of a scenario.

    ``frame``: augdrake.geo.LocalFrame of the mission origin; ``start_utc``: scenario epoch (ISO
    8601 with Z / offset, datetime, or Unix seconds); ``stream``: vehicle index, giving each
    vehicle its own Gauss-Markov streams unless a layer says ``shared: true``."""
    epoch = tidal.parse_utc(start_utc)
    layers = []
    for k, lc in enumerate(cfg.layers):
        try:
            src = _make_layer(lc, frame, epoch, stream)
        except InputError as e:
            if e.file is None:
                raise InputError(e.message, field=f"current.layers[{k}]."
                                 + (e.field or "")) from None
            raise
        sch = Schedule()
        for s in lc.schedule:
            ts = s.t_s if s.t_s is not None else tidal.parse_utc(s.time_utc) - epoch
            sch.add(ts, s.gain, s.ramp_s)
        layers.append(Layer(lc.name or f"{lc.type}{k}", src, sch))
    return CurrentField(layers)


def check_time_coverage(field: CurrentField, epoch_unix: float, duration_s: float, *,
                        built_epoch_unix: float | None = None,
                        duration_field: str = "duration_s") -> None:
    """Raise InputError when a run from ``epoch_unix`` for ``duration_s`` would ask a layer for
    a time it has no answer for (an event table, a harmonic prediction window or a model's
    records, without extrapolation), so that a run fails before it starts instead of hours
    into the simulation. Layers switched off (schedule gain 0) over the uncovered time pass.

    ``built_epoch_unix``: the epoch ``field`` was built at, when checking a run that starts
    elsewhere (batch sweeps); windows that are predicted from the epoch move with it.
    ``duration_field``: what the error calls the run's length (its field, and what to
    shorten) when the run ends after the data."""
    end = epoch_unix + duration_s
    for L in field.layers:
        get = getattr(L.source, "time_span_unix", None)
        span = get() if get is not None else None
        if span is None:
            continue
        lo, hi = span
        if built_epoch_unix is not None and getattr(L.source, "span_follows_epoch", False):
            lo, hi = lo + epoch_unix - built_epoch_unix, hi + epoch_unix - built_epoch_unix
        for a, b, edge in ((epoch_unix, min(lo, end), "start_utc"),
                           (max(hi, epoch_unix), end, duration_field)):
            if b > a and _queried(L.schedule, a - epoch_unix, b - epoch_unix):
                if end < lo or epoch_unix > hi:
                    what, edge = "lies outside", "start_utc"
                else:
                    what = "starts before" if edge == "start_utc" else "ends after"
                src = getattr(getattr(L.source, "signal", L.source), "source", None) or \
                    getattr(L.source, "path", None)
                hint = getattr(L.source, "span_hint", "")
                fix = (f", shorten {duration_field}, {hint}" if hint
                       else f" or shorten {duration_field}")
                raise InputError(
                    f"the run {tidal.iso_utc(epoch_unix)} .. {tidal.iso_utc(end)} {what} the "
                    f"data of current layer {L.name!r} ({tidal.iso_utc(lo)} .. "
                    f"{tidal.iso_utc(hi)}{' in ' + str(src) if src else ''}): move start_utc"
                    f"{fix}", field=edge)
        get_gaps = getattr(L.source, "gaps_unix", None)
        shift = (epoch_unix - built_epoch_unix if built_epoch_unix is not None and
                 getattr(L.source, "span_follows_epoch", False) else 0.0)
        for a, b in (get_gaps() if get_gaps is not None else []):
            a, b = a + shift, b + shift
            if max(a, epoch_unix) < min(b, end) and \
                    _queried(L.schedule, max(a, epoch_unix) - epoch_unix, min(b, end) - epoch_unix):
                src = getattr(getattr(L.source, "signal", L.source), "source", None)
                raise InputError(
                    f"the run {tidal.iso_utc(epoch_unix)} .. {tidal.iso_utc(end)} crosses a "
                    f"{(b - a) / 86400:.1f}-day gap in the data of current layer {L.name!r} "
                    f"({tidal.iso_utc(a)} .. {tidal.iso_utc(b)}{' in ' + str(src) if src else ''}"
                    f"): move start_utc or shorten {duration_field}", field="start_utc")


def check_position_coverage(field: CurrentField, points, duration_s: float) -> None:
    """Raise InputError when a mission point (start, waypoint: ``(label, north, east)``) lies
    where a layer without an answer there (a model grid or mesh without ``outside: hold``)
    would be asked during a run of ``duration_s``: found before the run, like a DEM that does
    not cover the mission, instead of when the glider gets there."""
    for L in field.layers:
        covers = getattr(L.source, "covers", None)
        if covers is None or not _queried(L.schedule, 0.0, duration_s):
            continue
        for label, n, e in points:
            if not covers(n, e):
                raise InputError(
                    f"{label} (north {n:.0f} m, east {e:.0f} m) lies outside the model of "
                    f"current layer {L.name!r} ({getattr(L.source, 'path', '')}): a run stops "
                    "there with an error; use a model that covers the mission, or give the "
                    "layer outside: hold (the nearest cell)", field="environment.current")


def _queried(schedule: Schedule, t0: float, t1: float) -> bool:
    """Whether a layer's gain is non-zero anywhere on [t0, t1] (piecewise linear between its
    breakpoints, so its value at the breakpoints inside and at both ends decides)."""
    if not schedule.steps:
        return True
    pts = [t0, t1] + [t for s in schedule.steps for t in (s[0], s[0] + s[2]) if t0 < t < t1]
    return any(schedule.gain(t) != 0.0 for t in pts)


__all__ = ["CurrentConfig", "LayerConfig", "RatioConfig", "ScheduleStep", "load_current_config",
           "resolve_paths", "make_current_source", "CurrentField", "Layer", "Schedule",
           "UniformCurrent", "TidalCurrent", "GaussMarkovCurrent", "check_time_coverage",
           "check_position_coverage"]
