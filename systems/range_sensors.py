"""Range sensors that look at the seafloor mesh in SceneGraph: Altimeter, Dvl, MultibeamSwath.

Each sensor is a plain object (no Context) whose ``ping(t, state, get_query, ...)`` returns
what a ping stores, from the plant's 12-vector and SceneGraph's QueryObject. The systems
holding them only move data (issue 24: one system per concern): the altimeter and the DVL ping
in periodic discrete updates of the vehicle's ``NavigationSuite`` (systems/navigation.py), the
multibeam, an image-like sensor, in its own ``Multibeam`` system (inputs ``query_object`` and
``state``). Their outputs are read from discrete state (no direct feedthrough: downstream
systems see the last ping, held).

How a ping is measured. Each beam is a ray from the sensor (vehicle origin + lever arm) along
a fixed body direction. The altimeter's and the DVL's beams are ray-cast, in compiled code
(``augdrake.environment.raycast``), against the triangles of the seafloor chunks registered in
SceneGraph: the sensor takes the QueryObject, asks the inspector which chunks under
its footprint are registered and intersects its beams with exactly those chunks' meshes (the
triangles of the OBJ files SceneGraph loaded, ``TileGrid.chunk_surface``), walking only the grid
cells each beam crosses (a few microseconds per ping). The multibeam swath renders, and so can
any sensor (``ranging="render"``, or ``rendered_ranges``): SceneGraph has no ray-cast query,
and its distance/penetration queries treat a mesh as its convex hull, but depth rendering
through the VTK engine sees the real mesh. A rendered ping draws one tiny depth image whose
pixel rays *are* the beams: a pinhole camera's pixel (u, v) looks along
``((u + 0.5 - W/2) / f, (v + 0.5 - H/2) / f, 1)`` in the camera frame, and the rendered depth
is the z-distance along the optical axis, so a beam's slant range is ``depth * |ray|``.
Altimeter and DVL use 3 x 3 images (centre and the four edge pixels), the multibeam one 1 x N
row; their pixel rays are the ray-cast beams too, so the two differ only by the render's
float32 quantization (measured: 0.03 mm on the Woods Hole DEM, 3 mm on a rough 35 deg cone;
where a beam grazes a slope, 1/sin(grazing angle) stretches the render's error along the
beam: 10 cm at 3 deg). Before measuring, a cheap bound from the DEM
(the shallowest seafloor under the footprint disc, and how steeply the beams descend at the
current attitude) proves "no bottom within range" in deep water and skips the ping; a skipped
ping is one whose every beam would have come back empty, so outputs do not depend on it. Every
tile under the footprint must be registered in SceneGraph, else the ping raises (a missing tile
is never reported as "no bottom").

With no QueryObject (``get_query()`` giving None: the port left unconnected, a kinematic run
without SceneGraph) and a TileGrid given, a sensor ray-casts the DEM grid instead
(``LocalDem.raycast``, the reference the rendering is tested against).

Noise is drawn from ``numpy.random.Philox(key=seed, counter=ping index)`` (one kept Philox per
sensor, reset to that fresh state at each ping): the same seed gives bit-identical readings
whatever the order or number of Contexts, and no global RNG is touched.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.geometry import (
    ClippingRange,
    DepthRange,
    DepthRenderCamera,
    GeometryVersion,
    QueryObject,
    RenderCameraCore,
    Role,
)
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.systems.framework import BasicVector, LeafSystem

from augdrake.config import check
from augdrake.environment import raycast
from augdrake.environment.tiles import TileGrid
from augdrake.sensors import STREAM_DVL_RANGE, STREAM_DVL_VELOCITY, NoiseStream

from .bathymetry import (RENDERER, R_WN, is_tile_registered, rotation_ned_body,
                         vehicle_world_pose)


@dataclass
class AltimeterConfig:
    """Single-beam altimeter (environment.md 8.4)."""
    period_s: float = field(default=4.0, metadata=check(gt=0.0))
    tilt_forward_deg: float = 26.0       # beam tilted forward of body-down (vertical at -26 pitch)
    cone_half_angle_deg: float = field(default=5.0, metadata=check(min=0.0, lt=45.0))
    min_range_m: float = field(default=2.0, metadata=check(gt=0.0))
    max_range_m: float = field(default=100.0, metadata=check(gt=0.0))
    sigma_m: float = field(default=0.1, metadata=check(min=0.0))
    sigma_fraction: float = field(default=0.005, metadata=check(min=0.0))
    dropout: float = field(default=0.02, metadata=check(min=0.0, max=1.0))
    mount_offset_m: tuple[float, float, float] = (0.0, 0.0, 0.0)   # sensor origin, body FRD
    seed: int = 0


@dataclass
class DvlConfig:
    """Four-beam Janus DVL looking down (environment.md 8.5)."""
    period_s: float = field(default=1.0, metadata=check(gt=0.0))
    beam_angle_deg: float = field(default=30.0, metadata=check(gt=0.0, lt=60.0))
    mount_yaw_deg: float = 45.0          # beam azimuths = mount_yaw + k*90 from body forward
    min_range_m: float = field(default=0.7, metadata=check(gt=0.0))
    max_range_m: float = field(default=90.0, metadata=check(gt=0.0))
    sigma_mps: float = field(default=0.005, metadata=check(min=0.0))   # per beam, radial
    sigma_range_m: float = field(default=0.0, metadata=check(min=0.0))
    water_track: bool = True             # fall back to velocity through the water (needs current)
    mount_offset_m: tuple[float, float, float] = (0.0, 0.0, 0.0)   # sensor origin, body FRD
    seed: int = 0


@dataclass
class MultibeamConfig:
    """Across-track swath (equidistant beam mode: beams are a pinhole camera's pixel rays)."""
    period_s: float = field(default=1.0, metadata=check(gt=0.0))
    beams: int = field(default=128, metadata=check(min=2))
    swath_deg: float = field(default=120.0, metadata=check(gt=0.0, lt=160.0))
    min_range_m: float = field(default=0.5, metadata=check(gt=0.0))
    max_range_m: float = field(default=150.0, metadata=check(gt=0.0))
    sigma_m: float = field(default=0.05, metadata=check(min=0.0))
    sigma_fraction: float = field(default=0.002, metadata=check(min=0.0))
    mount_offset_m: tuple[float, float, float] = (0.0, 0.0, 0.0)   # sensor origin, body FRD
    seed: int = 0


def _floats(state, n: int) -> list:
    """The first ``n`` entries of a state as Python floats, in one conversion (a numpy scalar
    read costs ~5x a list's, at every ping)."""
    if isinstance(state, np.ndarray):
        return state[:n].tolist()
    return [float(v) for v in state[:n]]


def _frame_from_axis(z_axis_b, x_hint_b) -> np.ndarray:
    """R_BC whose columns are the camera axes (x, y, z) in body coordinates."""
    z = np.asarray(z_axis_b, float)
    z /= np.linalg.norm(z)
    x = np.asarray(x_hint_b, float)
    x = x - z * (x @ z)
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    return np.column_stack([x, y, z])


class _DepthBeams:
    """A pinhole depth camera whose selected pixels are the beams of a sensor."""

    def __init__(self, renderer, W, H, fx, fy, R_BC, min_range, max_range, pixels,
                 p_BS=(0.0, 0.0, 0.0)):
        self.R_BC = R_BC
        self.X_BC = RigidTransform(RotationMatrix(R_BC), np.asarray(p_BS, float))
        self.pixels = np.asarray(pixels, int)          # [(u, v)] beam pixels
        u = self.pixels[:, 0] + 0.5 - W / 2.0
        v = self.pixels[:, 1] + 0.5 - H / 2.0
        rays = np.column_stack([u / fx, v / fy, np.ones(len(u))])
        self.scale = np.linalg.norm(rays, axis=1)      # slant range = depth * scale
        self.dirs_b = (R_BC @ (rays / self.scale[:, None]).T).T   # unit beam directions (body)
        self.max_off_axis = float(np.arccos(1.0 / self.scale.max()))
        near = max(0.05, 0.5 * min_range / self.scale.max())
        far_depth = max_range * 1.05
        # The ranges are checked here, at build time; the camera itself is made on the first
        # rendered ping: a ray-cast sensor never renders, and CameraInfo's module
        # (pydrake.systems.sensors, which loads pydrake.multibody) costs ~0.1 s to import.
        self._camera_args = (renderer, (W, H, fx, fy, W / 2.0, H / 2.0),
                             ClippingRange(near * 0.9, far_depth * 1.01),
                             DepthRange(near, far_depth))
        self._camera = None
        self.min_range = min_range
        self.max_range = max_range
        self._uv = (self.pixels[:, 1], self.pixels[:, 0])

    @property
    def camera(self) -> DepthRenderCamera:
        if self._camera is None:
            from pydrake.systems.sensors import CameraInfo
            renderer, intrinsics, clipping, depth_range = self._camera_args
            core = RenderCameraCore(renderer, CameraInfo(*intrinsics), clipping,
                                    RigidTransform())
            self._camera = DepthRenderCamera(core, depth_range)
        return self._camera

    def ranges(self, query: QueryObject, X_WB: RigidTransform) -> np.ndarray:
        img = query.RenderDepthImage(self.camera, query.inspector().world_frame_id(),
                                     X_WB.multiply(self.X_BC))
        d = np.asarray(img.data)[:, :, 0][self._uv].astype(np.float64)
        r = d * self.scale
        r[~np.isfinite(r) | (d <= 0) | (r < self.min_range) | (r > self.max_range)] = np.nan
        return r


class RangeSensor:
    """What every range sensor does per ping, as a plain object (no Context): the footprint
    bound, the registered-tile check, the ray cast or render of its beams, and its ping hooks.
    ``Altimeter``, ``Dvl`` and ``MultibeamSwath`` add their beams and readings; the systems
    holding them (``NavigationSuite``, ``Multibeam``) only move their inputs and outputs."""

    def __init__(self, name, grid: TileGrid | None, period, max_range, renderer,
                 p_BS=(0.0, 0.0, 0.0), ranging="raycast"):
        if ranging not in ("raycast", "render"):
            raise ValueError(f"{name}: ranging must be 'raycast' or 'render', not {ranging!r}")
        self.name = name
        self.grid = grid
        # "raycast": beams intersected with the registered chunks' triangles (needs the
        # TileGrid that made them); "render": a depth image through SceneGraph's renderer.
        self.ranging = ranging
        self.period = float(period)
        self.p_BS = np.asarray(p_BS, float)
        # Footprint discs are centred on the vehicle: widen them by the lever arm.
        self.max_range = float(max_range)
        self.reach = self.max_range + float(np.linalg.norm(self.p_BS))
        self.renderer = renderer
        self.renders = 0          # pings measured (ray-cast or rendered)
        self.skips = 0            # provably out of range: nothing measured
        self.dropped = 0          # altimeter dropouts drawn before measuring
        self._lever = float(np.linalg.norm(self.p_BS))
        # Slack of the attitude-aware bound over the rendering's own error (measured <= 0.03 mm;
        # this is the sensors' accuracy target, 0.5 % of range + 0.1 m).
        self._bound_margin = 0.1 + 0.005 * self.max_range
        self._gen = None            # (seed, Generator, reusable Philox state dict, its counter)
        self._down_b = np.empty(3)
        self._beam_rows = None      # the beams' body directions as float tuples (few beams)
        # (geometry version, chunk rectangle, all registered?, packed meshes of the
        # registered chunks there) last verified
        self._tiles_ok = None
        self._cast = None           # the compiled ray-cast kernel (see _load_cast)
        self._ping_hooks = []

    def add_ping_hook(self, hook) -> None:
        """Call ``hook(t, state, *values)`` after every ping, inside the update event, with
        the plant ``state`` the ping saw and the values it stores (Altimeter: altitude,
        valid; Dvl: the 6 velocity/valid/mode/altitude values and the 4 ranges; Multibeam:
        the N ranges and the 3N points). For logs (``augdrake.io.sensor_logs``): exactly one
        call per ping of a simulation; a side channel like the Slocum mission log, so use it
        with one Context at a time."""
        self._ping_hooks.append(hook)

    def provably_out_of_range(self, state) -> bool:
        """True when no beam can reach the seafloor within max range, from a lower bound of the
        seafloor depth under the footprint disc (radius = max range + lever arm).

        Two bounds, cheapest first: the seafloor lies deeper than the reach below the vehicle
        (any attitude); or, with the attitude, every beam's unit direction descends at most
        ``uz`` per metre, so a return needs ``range >= gap / uz``: out of range when the gap
        below the sensor's highest possible point exceeds ``max_range * uz`` (plus a margin far
        above the rendering error). A skipped ping is exactly a render whose every beam would
        have come back empty (NaN), so skipping changes no output."""
        if self.grid is None:
            return False
        d = float(state[2])
        gap = self.grid.min_depth_in_disc(float(state[0]), float(state[1]), self.reach) - d
        if gap > self.reach:
            return True
        top = gap - self._lever
        if top <= self._bound_margin:
            return False
        return top > self.max_range * max(self.steepest_descent(state), 0.0) + self._bound_margin

    def steepest_descent(self, state) -> float:
        """max over the beams of their unit direction's NED down component at the attitude of
        ``state``: the beams' body directions (constant) dotted with the NED down axis in body
        coordinates (the third row of R_NB, Z-Y-X Euler)."""
        phi, theta = float(state[3]), float(state[4])
        ct = math.cos(theta)
        d0, d1, d2 = -math.sin(theta), ct * math.sin(phi), ct * math.cos(phi)
        rows = self._beam_rows
        if rows is None:
            rows = self._beam_rows = tuple(tuple(r) for r in self.beams.dirs_b.tolist()) \
                if len(self.beams.dirs_b) <= 8 else ()
        if rows:
            # A few beams: Python floats, ~3x cheaper than the matrix-vector product (the same
            # sums in the same order: equal to it bit for bit, tests/perf/test_fast_paths.py)
            return max(r0 * d0 + r1 * d1 + r2 * d2 for r0, r1, r2 in rows)
        down_b = self._down_b
        down_b[0], down_b[1], down_b[2] = d0, d1, d2
        return float((self.beams.dirs_b @ down_b).max())

    def beam_ranges(self, query, state) -> np.ndarray:
        """Noiseless slant ranges of every beam (NaN = no return in range).

        With a QueryObject: measured against the seafloor meshes registered in SceneGraph
        (ray-cast, or rendered with ``ranging="render"``). With ``query=None`` (the
        ``query_object`` port left unconnected, e.g. a kinematic run without SceneGraph): the
        grid ray cast on the DEM's bilinear surface (``LocalDem.raycast``)."""
        r = self._measured(state, lambda: query)
        return np.full(len(self.beams.scale), np.nan) if r is None else r

    def rendered_ranges(self, query, state) -> np.ndarray:
        """The beams' ranges from a depth render of the registered meshes, whatever
        ``ranging`` says (the reference the ray cast is tested against); no out-of-range skip."""
        self.check_tiles(query, state)
        return self.beams.ranges(query, vehicle_world_pose(state))

    def _measured(self, state, get_query):
        """Beam ranges, or None when the ping is provably out of range. ``get_query()`` is only
        called when the seafloor can be in range (most pings in deep water never need the
        QueryObject)."""
        if self.provably_out_of_range(state):
            self.skips += 1
            return None
        return self._echo(state, get_query)

    def _echo(self, state, get_query) -> np.ndarray:
        """Measure every beam now (no out-of-range bound): NaN where no return in range."""
        beams = self.beams
        self.renders += 1
        query = get_query()
        if query is None:
            if self.grid is None:
                raise RuntimeError(f"{self.name}: query_object is not connected and no "
                                   "TileGrid was given: nothing to measure against")
            R_NB = rotation_ned_body(*state[3:6])
            r = self.grid.dem.raycast(self.origin_ned(state, R_NB), (R_NB @ beams.dirs_b.T).T,
                                      beams.max_range)
            r[r < beams.min_range] = np.nan
            return r
        meshes = self.check_tiles(query, state)
        if self.ranging == "render" or meshes is None:
            return beams.ranges(query, vehicle_world_pose(state))
        return self.cast_ranges(state, meshes)

    def _load_cast(self):
        """Load (or compile) the ray-cast machine code now, while the diagram is built, not
        inside the first ping of a run (as the plant does with its derivatives)."""
        self._cast = raycast.kernels()["cast_beams"]
        hdr, data = raycast.pack_surfaces([])
        self._cast(np.zeros(12), self.beams.dirs_b, self.p_BS, self.beams.min_range,
                   self.beams.max_range, hdr, data, np.empty(len(self.beams.scale)))

    def cast_ranges(self, state, meshes) -> np.ndarray:
        """The beams ray-cast against ``meshes`` (``raycast.pack_surfaces``), with the
        rendering's range gate: NaN outside [min_range, max_range]."""
        if self._cast is None:
            self._load_cast()
        beams = self.beams
        r = np.empty(len(beams.scale))
        self._cast(np.asarray(state, dtype=np.float64), beams.dirs_b, self.p_BS,
                   beams.min_range, beams.max_range, meshes[0], meshes[1], r)
        return r

    def origin_ned(self, state, R_NB=None) -> np.ndarray:
        """NED position of the sensor (vehicle origin + lever arm)."""
        p = np.asarray(state[0:3], float)
        if not self.p_BS.any():
            return p
        if R_NB is None:
            R_NB = rotation_ned_body(*state[3:6])
        return p + R_NB @ self.p_BS

    def check_tiles(self, query, state):
        """Raise unless every chunk under the footprint disc that has a mesh is registered in
        SceneGraph. Returns the packed meshes of the registered chunks of the footprint's chunk
        rectangle (what the ray cast intersects), or None without a TileGrid."""
        if self.grid is None:
            return None
        insp = query.inspector()
        n, e = float(state[0]), float(state[1])
        # Registrations change SceneGraph's perception geometry version. Once every chunk of the
        # footprint's chunk rectangle is seen registered, later footprints in the same rectangle
        # need no name look-ups until the version changes.
        C, r = self.grid.C, self.reach
        rect = (math.floor((e - r) / C), math.floor((e + r) / C),
                math.floor((n - r) / C), math.floor((n + r) / C))
        version = insp.geometry_version()      # a view of the live version: copy to keep
        ok = self._tiles_ok
        if ok is not None and ok[1] == rect and ok[0].IsSameAs(version, Role.kPerception):
            if ok[2]:
                return ok[3]
        else:
            ok = None
        for k in self.grid.chunk_keys_in_disc(n, e, self.reach):
            if not is_tile_registered(insp, k) and self.grid.chunk_mesh_path(k) is not None:
                raise RuntimeError(
                    f"{self.name}: seafloor tile {k} under the beam footprint at n={n:.0f} "
                    f"e={e:.0f} is not loaded (call BathymetryTiles.install(simulator); "
                    "or shorten bathymetry.update_period_s)")
        if ok is None:
            keys = self.grid.chunk_keys_in_rect(*rect)
            registered = [k for k in keys if is_tile_registered(insp, k)]
            meshes = raycast.pack_surfaces(self.grid.chunk_surface(k) for k in registered) \
                if self.ranging == "raycast" else None
            ok = self._tiles_ok = (GeometryVersion(version), rect,
                                   len(registered) == len(keys), meshes)
        return ok[3]

    def _rng(self, seed, t):
        """The Generator of the ping at time t: Philox(key=seed, counter=ping index), fresh.

        Building a Philox costs ~8-10 us (it gathers OS entropy for a SeedSequence it then
        ignores); setting a kept Philox to the same fresh state (counter, empty buffer) costs
        ~1 us and yields the identical stream."""
        k = int(round(t / self.period))
        gen = self._gen
        if gen is None or gen[0] != seed:
            bg = np.random.Philox(key=seed, counter=0)
            st = bg.state
            gen = self._gen = (seed, np.random.Generator(bg), st, st["state"]["counter"])
        if not 0 <= k < 2**64:
            return np.random.Generator(np.random.Philox(key=seed, counter=k))
        gen[3][0] = k
        g = gen[1]
        g.bit_generator.state = gen[2]
        return g



class Altimeter(RangeSensor):
    """Single-beam altimeter.

    A ping stores [altitude_m, valid, time of the ping]: altitude_m is the slant range to the
    seafloor along the beam cone (the shortest of its centre ray and four rays on the cone),
    with noise sigma_m + sigma_fraction * r, NaN when invalid; valid is 1 for a return within
    [min_range, max_range] and no dropout. ``NavigationSuite`` holds it between pings (outputs
    ``altitude_m``, ``altitude_valid``, ``altitude`` and ``altimeter_reading``).

    The ping spacing (``schedule``) follows the Slocum mission's c_alt_time when given (from
    ``SlocumController.altimeter_ping_interval_s``): < 0 the altimeter is off (NaN / 0), 0 it
    pings every period, N > 0 at the first period instant at least N s after its last ping.
    """

    OFF, HOLD, PING = range(3)
    INITIAL = (math.nan, 0.0, -math.inf)       # no ping yet

    def __init__(self, cfg: AltimeterConfig = AltimeterConfig(), grid: TileGrid | None = None,
                 name="glider/altimeter", renderer=RENDERER, ranging="raycast"):
        super().__init__(name, grid, cfg.period_s, cfg.max_range_m, renderer, cfg.mount_offset_m,
                         ranging)
        self.cfg = cfg
        tilt = math.radians(cfg.tilt_forward_deg)
        z_b = [math.sin(tilt), 0.0, math.cos(tilt)]        # forward of body-down
        R_BC = _frame_from_axis(z_b, [0.0, 1.0, 0.0])
        t = max(math.tan(math.radians(cfg.cone_half_angle_deg)), 1e-6)
        f = 1.0 / t
        self.beams = _DepthBeams(renderer, 3, 3, f, f, R_BC, cfg.min_range_m, cfg.max_range_m,
                                 [(1, 1), (2, 1), (0, 1), (1, 2), (1, 0)], self.p_BS)
        self.beam_dir_body = np.array(z_b)
        if self.ranging == "raycast":
            self._load_cast()

    def measure(self, query, state) -> float:
        """Noiseless slant range (m) of the cone return, NaN for no bottom in range."""
        return self._cone_range(self._measured(state, lambda: query))

    @staticmethod
    def _cone_range(r) -> float:
        # fmin ignores NaN (NaN only when every ray is): nanmin's value in one ufunc call
        return math.nan if r is None else float(np.fmin.reduce(r))

    @staticmethod
    def schedule(t: float, last_ping_t: float, interval: float | None) -> int:
        """OFF, HOLD (keep the last ping) or PING at period instant t, given the last ping's
        time and the commanded spacing (None: every period)."""
        if interval is None:
            return Altimeter.PING
        if interval < 0.0:
            return Altimeter.OFF
        if t - last_ping_t < interval - 1e-9:
            return Altimeter.HOLD
        return Altimeter.PING

    def ping(self, t: float, state, get_query) -> list:
        """[altitude_m, valid, t] of a ping at t from the plant ``state``; ``get_query()`` gives
        the QueryObject (or None), called only when the seafloor can be in range."""
        c = self.cfg
        r, valid = math.nan, 0.0
        if self.provably_out_of_range(state):
            self.skips += 1
        else:
            # Each ping has its own generator (Philox counter = ping index) whose first draw is
            # the dropout: drawn before measuring, a dropped ping measures nothing, and the
            # readings are those of drawing it after a return.
            g = self._rng(c.seed, t)
            if g.random() >= c.dropout:
                r = self._cone_range(self._echo(state, get_query))
                if math.isfinite(r):
                    r = r + g.standard_normal() * (c.sigma_m + c.sigma_fraction * r)
                    valid = 1.0 if c.min_range_m <= r <= c.max_range_m else 0.0
            else:
                self.dropped += 1
        r = r if valid else math.nan
        for hook in self._ping_hooks:
            hook(t, state, r, valid)
        return [r, valid, t]


class Dvl(RangeSensor):
    """Four-beam Janus DVL.

    A ping stores ``dvl_velocity_body`` (3, m/s, body FRD, of the transducer: v + omega x
    mount_offset; over ground in bottom track, through the water in water track; NaN with no
    solution), ``dvl_valid`` (1/0), ``dvl_mode`` (0 none, 1 bottom track, 2 water track),
    ``dvl_altitude_m`` (mean valid beam range x cos(beam angle); NaN without bottom lock) as
    one 6-vector, and ``dvl_ranges_m`` (4 slant ranges). Bottom track needs >= 3 beams with a
    return; each beam's radial velocity (velocity over ground projected on the beam, plus noise
    sigma_mps) enters a least-squares solve. The water-track fallback needs the current.
    """

    def __init__(self, cfg: DvlConfig = DvlConfig(), grid: TileGrid | None = None,
                 name="glider/dvl", renderer=RENDERER, ranging="raycast"):
        super().__init__(name, grid, cfg.period_s, cfg.max_range_m, renderer, cfg.mount_offset_m,
                         ranging)
        self.cfg = cfg
        yaw = math.radians(cfg.mount_yaw_deg)
        R_BC = _frame_from_axis([0.0, 0.0, 1.0], [math.cos(yaw), math.sin(yaw), 0.0])
        f = 1.0 / math.tan(math.radians(cfg.beam_angle_deg))
        self.beams = _DepthBeams(renderer, 3, 3, f, f, R_BC, cfg.min_range_m, cfg.max_range_m,
                                 [(2, 1), (1, 2), (0, 1), (1, 0)], self.p_BS)
        if self.ranging == "raycast":
            self._load_cast()
        # Counter-based noise (ping index k = t / period), like the navigation sensors: a
        # deep-water ping costs a few us of Python floats instead of a reseeded numpy Generator
        self._noise_v = NoiseStream(cfg.seed, STREAM_DVL_VELOCITY, 4)
        self._noise_r = NoiseStream(cfg.seed, STREAM_DVL_RANGE, 4)
        self._B_pinv = np.linalg.pinv(self.beams.dirs_b)
        self._P_rows = self._B_pinv.tolist()        # the same, as floats for the scalar ping
        init = np.full(6, np.nan)
        init[3] = 0.0
        init[4] = 0.0
        self.initial = init.copy()
        self.initial.setflags(write=False)
        self._out_init = init
        self._no_ranges = np.full(4, np.nan)
        self._no_ranges.setflags(write=False)
        self._p_BS_f = tuple(float(v) for v in self.p_BS)

    def measure_ranges(self, query, state) -> np.ndarray:
        return self.beam_ranges(query, state)

    def water_track_solver(self) -> np.ndarray:
        """Least-squares velocity from all four radial beams: the beam geometry is fixed, so
        its pseudo-inverse is computed once (measured: ~100 us of lstsq per ping otherwise;
        equal to lstsq to ~1e-16)."""
        return self._B_pinv

    def ping(self, t: float, state, get_query, current_ned=None):
        """(the 6 velocity/valid/mode/altitude values, the 4 ranges) of a ping at t from the
        plant ``state``; ``current_ned`` (3 floats, or None: no water track)."""
        c = self.cfg
        ranges = self._measured(state, get_query)        # None: provably no bottom in range
        n_ok = 0
        if ranges is not None:
            ok = np.isfinite(ranges)
            n_ok = int(np.count_nonzero(ok))
        k = int(round(t / self.period))
        B = self.beams.dirs_b
        _, _, _, phi, th, psi, u, v, w, w0, w1, w2 = _floats(state, 12)
        # Velocity of the transducer: v + omega x r (lever arm from the vehicle origin), in the
        # operation order of np.cross (which costs ~15 us on 3-vectors).
        r0, r1, r2 = self._p_BS_f
        vb0 = u + (w1 * r2 - w2 * r1)
        vb1 = v + (w2 * r0 - w0 * r2)
        vb2 = w + (w0 * r1 - w1 * r0)
        out = self._out_init.copy()
        sig = c.sigma_mps
        n0, n1, n2, n3 = self._noise_v.normals(k)
        if n_ok >= 3:
            radial = B @ np.array([vb0, vb1, vb2]) + np.array([n0, n1, n2, n3]) * sig
            sol, *_ = np.linalg.lstsq(B[ok], radial[ok], rcond=None)
            out[0:3] = sol
            out[3], out[4] = 1.0, 1.0
            out[5] = float(np.mean(ranges[ok])) * math.cos(math.radians(c.beam_angle_deg))
        elif c.water_track and current_ned is not None:
            # The least-squares solve of the four radial velocities B v_rel + noise is
            # v_rel + pinv(B) noise (pinv(B) B = I): the same solution to rounding (~1e-17) as
            # the matrix products, in scalar form with R_NB^T c (Z-Y-X Euler) written out
            # (measured: ~9 us less per ping, most of a deep-water ping).
            cn, ce, cd = current_ned
            cf, sf, ct, st = math.cos(phi), math.sin(phi), math.cos(th), math.sin(th)
            cp, sp = math.cos(psi), math.sin(psi)
            P = self._P_rows
            n0, n1, n2, n3 = n0 * sig, n1 * sig, n2 * sig, n3 * sig
            e0 = P[0][0] * n0 + P[0][1] * n1 + P[0][2] * n2 + P[0][3] * n3
            e1 = P[1][0] * n0 + P[1][1] * n1 + P[1][2] * n2 + P[1][3] * n3
            e2 = P[2][0] * n0 + P[2][1] * n1 + P[2][2] * n2 + P[2][3] * n3
            out[0] = vb0 - (ct * cp * cn + ct * sp * ce - st * cd) + e0
            out[1] = vb1 - ((sf * st * cp - cf * sp) * cn + (sf * st * sp + cf * cp) * ce
                            + sf * ct * cd) + e1
            out[2] = vb2 - ((cf * st * cp + sf * sp) * cn + (cf * st * sp - sf * cp) * ce
                            + cf * ct * cd) + e2
            out[3], out[4] = 1.0, 2.0
        if ranges is None:
            ranges = self._no_ranges
        if c.sigma_range_m > 0:
            ranges = ranges + np.array(self._noise_r.normals(k)) * c.sigma_range_m
        for hook in self._ping_hooks:
            hook(t, state, out, ranges)
        return out, ranges


class MultibeamSwath(RangeSensor):
    """Across-track multibeam echosounder (fan of ``cfg.beams`` beams in the body y-z plane):
    a ping gives N slant ranges (NaN = no return) and the 3N seafloor points in NED ([n0, e0,
    d0, n1, ...], NaN with no return). Beam i points ``beam_angles_rad[i]`` from body-down
    toward starboard; beams are equidistant on a flat bottom (tangent-spaced), the pixel rays
    of a 1 x N pinhole camera."""

    def __init__(self, cfg: MultibeamConfig = MultibeamConfig(), grid: TileGrid | None = None,
                 name="glider/multibeam", renderer=RENDERER):
        # The swath is an image-like sensor: it stays rendered (issue 24's design); the ray
        # cast would serve it too (its pixel rays are its beams).
        super().__init__(name, grid, cfg.period_s, cfg.max_range_m, renderer, cfg.mount_offset_m,
                         "render")
        self.cfg = cfg
        N = cfg.beams
        R_BC = _frame_from_axis([0.0, 0.0, 1.0], [0.0, 1.0, 0.0])   # image row -> starboard
        fx = (N - 1) / (2.0 * math.tan(math.radians(cfg.swath_deg) / 2.0))
        # The single image row sees a thin slab along track; a tall fy keeps it narrow.
        self.beams = _DepthBeams(renderer, N, 1, fx, fx * 10.0, R_BC, cfg.min_range_m,
                                 cfg.max_range_m, [(i, 0) for i in range(N)], self.p_BS)
        self.beam_angles_rad = np.arctan((np.arange(N) + 0.5 - N / 2.0) / fx)
        self._no_ranges = np.full(N, np.nan)
        self._no_points = np.full(3 * N, np.nan)

    def measure(self, query, state) -> np.ndarray:
        return self.beam_ranges(query, state)

    def ping(self, t: float, state, get_query):
        """(N ranges, 3N points) of a ping at t from the plant ``state``."""
        c = self.cfg
        r = self._measured(state, get_query)
        if r is None:
            # No return: no noise is drawn and every point is origin + NaN * direction, i.e.
            # the same quiet NaN as the ranges.
            for hook in self._ping_hooks:
                hook(t, state, self._no_ranges, self._no_points)
            return self._no_ranges, self._no_points
        ok = np.isfinite(r)
        if ok.any() and (c.sigma_m > 0 or c.sigma_fraction > 0):
            g = self._rng(c.seed, t)
            r = r + g.standard_normal(len(r)) * (c.sigma_m + c.sigma_fraction * np.where(ok, r, 0))
        R_NB = rotation_ned_body(*state[3:6])
        dirs_n = (R_NB @ self.beams.dirs_b.T).T
        pts = self.origin_ned(state, R_NB)[None, :] + r[:, None] * dirs_n
        pts = pts.ravel()
        for hook in self._ping_hooks:
            hook(t, state, r, pts)
        return r, pts


class Multibeam(LeafSystem):
    """The multibeam swath (``MultibeamSwath``, in ``swath``) as its own rendering system.

    Inputs ``query_object`` (connect ``scene_graph.get_query_output_port()``) and ``state``
    (the plant's 12-vector); a periodic discrete update at ``cfg.period_s``; outputs (held
    between pings) ``multibeam_ranges_m`` (N, m) and ``multibeam_points_ned`` (3N, m).
    """

    def __init__(self, cfg: MultibeamConfig = MultibeamConfig(), grid: TileGrid | None = None,
                 name="glider/multibeam", renderer=RENDERER):
        super().__init__()
        self.set_name(name)
        self.swath = MultibeamSwath(cfg, grid, name, renderer)
        self.cfg = cfg
        N = cfg.beams
        self._query = self.DeclareAbstractInputPort("query_object",
                                                    AbstractValue.Make(QueryObject()))
        self._state = self.DeclareVectorInputPort("state", 12)
        self._xd = self.DeclareDiscreteState(BasicVector(np.full(N, np.nan)))
        self._xp = self.DeclareDiscreteState(BasicVector(np.full(3 * N, np.nan)))
        self.DeclarePeriodicDiscreteUpdateEvent(cfg.period_s, 0.0, self._ping)
        self.DeclareVectorOutputPort(
            "multibeam_ranges_m", N,
            lambda c, o: o.SetFromVector(c.get_discrete_state(self._xd).value()),
            prerequisites_of_calc={self.xd_ticket()})
        self.DeclareVectorOutputPort(
            "multibeam_points_ned", 3 * N,
            lambda c, o: o.SetFromVector(c.get_discrete_state(self._xp).value()),
            prerequisites_of_calc={self.xd_ticket()})

    def add_ping_hook(self, hook) -> None:
        self.swath.add_ping_hook(hook)

    def _ping(self, context, discrete_state):
        r, pts = self.swath.ping(
            context.get_time(), self._state.Eval(context),
            lambda: self._query.Eval(context) if self._query.HasValue(context) else None)
        discrete_state.get_mutable_vector(self._xd).SetFromVector(r)
        discrete_state.get_mutable_vector(self._xp).SetFromVector(pts)


@dataclass
class SeafloorCameraConfig:
    """Optional down/forward-looking camera (off unless a builder adds it)."""
    period_s: float = field(default=10.0, metadata=check(gt=0.0))
    width: int = field(default=320, metadata=check(min=1))
    height: int = field(default=240, metadata=check(min=1))
    fov_y_deg: float = field(default=60.0, metadata=check(gt=0.0, lt=170.0))
    tilt_forward_deg: float = 30.0      # optical axis: forward of body-down by this angle
    max_range_m: float = field(default=50.0, metadata=check(gt=0.0))


def add_seafloor_camera(builder, scene_graph, vehicle_pose, cfg: SeafloorCameraConfig =
                        SeafloorCameraConfig(), renderer=RENDERER):
    """A Drake RgbdSensorDiscrete on the vehicle's SceneGraph frame (``VehiclePose``), rendering
    the seafloor mesh in colour and depth every ``cfg.period_s``. Its ``color_image`` /
    ``depth_image_32f`` outputs are images (RGBA8, metres). Keep ``max_range_m`` within the
    ``max_sensor_range_m`` given to ``add_bathymetry``: only chunks within that reach are
    registered, so a longer camera would see a cropped seafloor."""
    from pydrake.geometry import ColorRenderCamera
    from pydrake.systems.sensors import CameraInfo, RgbdSensor, RgbdSensorDiscrete
    tilt = math.radians(cfg.tilt_forward_deg)
    R_BC = _frame_from_axis([math.sin(tilt), 0.0, math.cos(tilt)], [0.0, 1.0, 0.0])
    core = RenderCameraCore(renderer, CameraInfo(cfg.width, cfg.height,
                                                 math.radians(cfg.fov_y_deg)),
                            ClippingRange(0.2, cfg.max_range_m), RigidTransform())
    sensor = RgbdSensor(vehicle_pose.frame_id, RigidTransform(RotationMatrix(R_BC), [0, 0, 0]),
                        ColorRenderCamera(core, False),
                        DepthRenderCamera(core, DepthRange(0.25, cfg.max_range_m * 0.999)))
    cam = builder.AddSystem(RgbdSensorDiscrete(sensor, cfg.period_s, render_label_image=False))
    cam.set_name(f"{vehicle_pose.get_name().split('/')[0]}/camera")
    builder.Connect(scene_graph.get_query_output_port(), cam.query_object_input_port())
    return cam


__all__ = ["Altimeter", "AltimeterConfig", "Dvl", "DvlConfig", "Multibeam", "MultibeamConfig",
           "MultibeamSwath", "RangeSensor", "SeafloorCameraConfig", "add_seafloor_camera", "R_WN"]
