"""Bathymetry in SceneGraph: the NED -> Drake-world converter, vehicle poses as a FramePoseVector
source, and ``BathymetryTiles``, which registers and removes seafloor tiles while the run goes on.

**Drake world frame = ENU** (x east, y north, z up, metres, origin at the mission origin). The
plant is NED (x north, y east, z down = depth) with a body frame FRD. :func:`ned_to_world` is the
single conversion point for poses (``augdrake.environment.tiles`` writes mesh vertices with the
same rule, ``(e, n, -depth)``). Body frames keep their FRD axes in SceneGraph, so a sensor mount
given in body FRD is used unchanged.

Tile swaps. SceneGraph geometry lives in SceneGraph's Context; a LeafSystem's events may only
change their own Context, so tiles cannot be added from inside an event. ``BathymetryTiles``
therefore has the vehicles' ``state`` inputs and the tile policy, and applies its decisions to the
SceneGraph Context *between* simulation steps: ``tiles.install(simulator)`` sets the Simulator's
monitor (called after every step), which every ``update_period_s`` of simulated time evaluates the
positions, asks the pure ``TileManager`` what to load and evict, and registers/removes the meshes
(``SceneGraph.RegisterGeometry(context, ...)`` / ``RemoveGeometry(context, ...)``). Tile arrays are
immutable and a step never sees a half-swapped tile (environment.md section 7.3). The range
sensors check that every tile under their footprint is registered and raise rather than ever
reporting a missing tile as "no bottom".
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.geometry import (
    FramePoseVector,
    GeometryFrame,
    GeometryInstance,
    MakePhongIllustrationProperties,
    MakeRenderEngineVtk,
    Mesh,
    PerceptionProperties,
    RenderEngineVtkParams,
    Rgba,
    Role,
    SceneGraph,
)
from pydrake.geometry import RenderLabel
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix
from pydrake.systems.framework import EventStatus, LeafSystem

from augdrake.environment.dem import DemConfig, LocalDem, check_coverage, load_dem
from augdrake.environment.tiles import TileGrid, TileManager
from augdrake.physics.glider import NO_BOTTOM

# R_WN: NED axes expressed in the ENU world (columns are n, e, d in world coordinates).
R_WN = np.array([[0.0, 1.0, 0.0],
                 [1.0, 0.0, 0.0],
                 [0.0, 0.0, -1.0]])
_R_WN = RotationMatrix(R_WN)

RENDERER = "augdrake_vtk"
TILE_PREFIX = "seafloor_"
SEAFLOOR_LABEL = 1


def rotation_ned_body(phi: float, theta: float, psi: float) -> np.ndarray:
    """R_NB for Z-Y-X Euler angles (roll phi, pitch theta, yaw psi): body FRD -> NED."""
    return RollPitchYaw(phi, theta, psi).ToRotationMatrix().matrix()


def ned_to_world(state) -> RigidTransform:
    """X_WB from a plant ``state`` (or at least its first 6 entries: NED position, Z-Y-X Euler).

    The one NED -> Drake-world converter: p_W = (e, n, -d) and R_WB = R_WN R_NB, body axes FRD.
    """
    x, y, z, phi, theta, psi = (float(v) for v in state[:6])
    R_NB = RollPitchYaw(phi, theta, psi).ToRotationMatrix()
    return RigidTransform(_R_WN.multiply(R_NB), [y, x, -z])


_pose_memo = [b"", None]


def vehicle_world_pose(state) -> RigidTransform:
    """``ned_to_world(state)`` remembered for the last state (compared bitwise): at a ping the
    vehicle's SceneGraph pose and every range sensor that renders need the same X_WB. Treat the
    result as read-only (it is shared)."""
    key = np.asarray(state[:6], float).tobytes()
    if key != _pose_memo[0]:
        _pose_memo[1] = ned_to_world(state)
        _pose_memo[0] = key
    return _pose_memo[1]


def ned_point_to_world(p_ned) -> np.ndarray:
    p = np.asarray(p_ned, float)
    return p[..., [1, 0, 2]] * np.array([1.0, 1.0, -1.0])


def world_point_to_ned(p_w) -> np.ndarray:
    p = np.asarray(p_w, float)
    return p[..., [1, 0, 2]] * np.array([1.0, 1.0, -1.0])


def add_vtk_renderer(scene_graph: SceneGraph, name: str = RENDERER) -> str:
    """Add the headless VTK render engine (EGL) the range sensors render depth with, once.

    Without a GPU, EGL renders through Mesa's llvmpipe, which by default hands every frame to
    one worker thread per core. The range sensors' frames are 3 x 3 (or 1 x N) pixels, far too
    small to split, and waking the workers after milliseconds of simulation costs more than the
    drawing (measured in benchmark (b): ~540 -> ~440 us per ping render on this 2-core machine,
    images bit-identical). So unless the user chose otherwise, llvmpipe draws on the calling
    thread. Mesa reads the variable when its first screen is created, i.e. before the first
    render engine of the process; other drivers ignore it."""
    os.environ.setdefault("LP_NUM_THREADS", "0")
    if not scene_graph.HasRenderer(name):
        scene_graph.AddRenderer(name, MakeRenderEngineVtk(RenderEngineVtkParams(backend="EGL")))
    return name


class VehiclePose(LeafSystem):
    """FramePoseVector source for one vehicle: registers a body frame (FRD axes) in SceneGraph
    and publishes its pose from the plant's ``state`` through :func:`ned_to_world`.

    Connect ``geometry_pose`` to ``scene_graph.get_source_pose_port(system.source_id)``.
    Optional ``visual`` geometry (e.g. a Capsule) is attached with an illustration role.
    """

    def __init__(self, scene_graph: SceneGraph, name: str, visual=None):
        super().__init__()
        self.set_name(f"{name}/pose")
        self.source_id = scene_graph.RegisterSource(f"{name}/pose")
        self.frame_id = scene_graph.RegisterFrame(self.source_id, GeometryFrame(f"{name}/body"))
        if visual is not None:
            gid = scene_graph.RegisterGeometry(
                self.source_id, self.frame_id,
                GeometryInstance(RigidTransform(RotationMatrix.MakeYRotation(math.pi / 2)),
                                 visual, f"{name}/hull"))
            scene_graph.AssignRole(self.source_id, gid,
                                   MakePhongIllustrationProperties([0.9, 0.8, 0.1, 1.0]))
        self._state = self.DeclareVectorInputPort("state", 12)
        self.DeclareAbstractOutputPort(
            "geometry_pose", lambda: AbstractValue.Make(FramePoseVector()), self._calc,
            prerequisites_of_calc={self._state.ticket()})

    def _calc(self, context, output):
        poses = output.get_mutable_value()
        poses.clear()
        poses.set_value(self.frame_id, vehicle_world_pose(self._state.Eval(context)))


def _perception_props(renderer: str) -> PerceptionProperties:
    p = PerceptionProperties()
    p.AddProperty("label", "id", RenderLabel(SEAFLOOR_LABEL))
    p.AddProperty("phong", "diffuse", Rgba(0.55, 0.5, 0.4, 1.0))
    return p


class BathymetryTiles(LeafSystem):
    """Keeps the seafloor tiles around every vehicle registered in SceneGraph.

    Registered geometry = the render chunks (``TileGrid.chunk_m``, default 375 m) within the
    pin radius of any vehicle, named ``seafloor_<ci>_<cj>``, anchored in the world frame; the
    1500 m tiles are the cache unit (``TileManager``).

    Inputs: ``<vehicle>_state`` (12) for each name in ``vehicles`` (only the NED position is
    used). Call :meth:`install` on the Simulator before ``Initialize()``/``AdvanceTo()``; the
    swaps happen between steps (see the module docstring), at most every ``update_period_s`` of
    simulated time. Tiles get a perception role (for depth rendering: multibeam, camera) and,
    with ``illustration=True``, an illustration role (Meshcat). While a chunk is registered its
    mesh's triangles are held too (``TileGrid.chunk_surface``): the altimeter and the DVL
    ray-cast those.
    """

    def __init__(self, scene_graph: SceneGraph, grid: TileGrid, manager: TileManager,
                 vehicles=("glider",), update_period_s: float = 1.0,
                 renderer: str = RENDERER, illustration: bool = False):
        super().__init__()
        self.set_name("bathymetry/tiles")
        self.scene_graph = scene_graph
        self.grid = grid
        self.manager = manager
        self.period = float(update_period_s)
        self.renderer = renderer
        self.illustration = illustration
        self.source_id = scene_graph.RegisterSource("bathymetry")
        self.vehicles = tuple(vehicles)
        self._ports = [self.DeclareVectorInputPort(f"{v}_state", 12) for v in self.vehicles]
        self._gids: dict = {}      # key -> GeometryId (for the one Context being simulated)
        self._next_t = -math.inf
        self._last_pos = None
        self._root = self._ctx = None   # the last root context and this system's context in it
        # Re-plan after this much motion (L1, m): well inside the pin margin and hysteresis.
        # The schedule (check every update_period_s, re-plan past this threshold) is part of the
        # results, not only of the coverage: which chunks are registered at a ping can change a
        # rendered depth in its last float32 bits where two chunks share boundary cells
        # (measured: checking every 3.8 s instead changed one range reading in the dba by 1e-5 m).
        self.move_threshold = max(1.0, 0.1 * manager.hysteresis)
        self.swap_log: list = []   # (t, loaded keys, evicted keys)

    # ---- applying decisions to SceneGraph's Context

    def positions(self, root_context):
        if root_context is not self._root:
            # The monitor passes the same root context at every step: look this system's
            # context up in it once (held with the root, which owns it)
            self._root, self._ctx = root_context, self.GetMyContextFromRoot(root_context)
        ctx = self._ctx
        out = []
        for p in self._ports:
            x = p.Eval(ctx)
            out.append((float(x[0]), float(x[1])))
        return out

    def apply(self, root_context, force: bool = False) -> bool:
        """Register/remove tiles for the vehicles' current positions. Returns True if changed.

        Skipped while no vehicle has moved more than ``move_threshold_m`` since the last update
        (the pin margin is far larger, so the footprint stays covered)."""
        pos = self.positions(root_context)
        last = self._last_pos
        if not force and last is not None and len(pos) == len(last):
            thr = self.move_threshold
            for (a0, a1), (b0, b1) in zip(pos, last):
                if abs(a0 - b0) + abs(a1 - b1) >= thr:
                    break
            else:
                return False
        self._last_pos = pos
        load, evict = self.manager.update(pos)
        # Prefetch: mesh files of the cached neighbourhood are written ahead of need, so a
        # registration only parses a cached file (cheap when nothing changed: paths are memoised).
        self.manager.prepare()
        if not load and not evict:
            return False
        sg = self.scene_graph
        sgc = sg.GetMyMutableContextFromRoot(root_context)
        for k in evict:
            gid = self._gids.pop(k, None)
            if gid is not None:
                sg.RemoveGeometry(sgc, self.source_id, gid)
            self.grid.drop_chunk_surface(k)
        for k in load:
            path = self.grid.chunk_mesh_path(k)
            if path is None:   # the chunk is all unknown bottom: nothing to render
                continue
            # The same mesh's triangles, for the ray-cast altimeter and DVL, held while the
            # chunk is registered.
            self.grid.chunk_surface(k)
            gi = GeometryInstance(RigidTransform(), Mesh(str(path)), tile_name(k))
            gi.set_perception_properties(_perception_props(self.renderer))
            if self.illustration:
                gi.set_illustration_properties(
                    MakePhongIllustrationProperties([0.55, 0.5, 0.4, 1.0]))
            self._gids[k] = sg.RegisterGeometry(sgc, self.source_id, sg.world_frame_id(), gi)
        self.swap_log.append((root_context.get_time(), list(load), list(evict)))
        return True

    def install(self, simulator, chain=None):
        """Load the initial tiles now and keep them updated from the Simulator's monitor.

        ``chain``: an optional monitor of your own, called first (its status is returned when it
        is not successful)."""
        root = simulator.get_mutable_context()
        self._gids.clear()
        self._last_pos = None
        self.apply(root, force=True)
        self._next_t = root.get_time() + self.period

        # Called after every step: keep the no-op path to a time comparison (no new
        # EventStatus). Severities compare as enums: Drake 1.58's are not ints.
        succeeded = EventStatus.Succeeded()
        stop = (EventStatus.Severity.kReachedTermination, EventStatus.Severity.kFailed)
        period, apply = self.period, self.apply
        # The chained monitor returns one and the same success object step after step
        # (augdrake.run's does): its severity is read once, not at every step (2.5 us each).
        going = [None]

        def monitor(ctx):
            if chain is not None:
                st = chain(ctx)
                if st is not None and st is not going[0]:
                    if st.severity() in stop:
                        return st
                    going[0] = st
            t = ctx.get_time()
            if t >= self._next_t:
                apply(ctx)
                self._next_t = t + period
            return succeeded

        simulator.set_monitor(monitor)

    @property
    def loaded_keys(self):
        return sorted(self._gids)


def tile_name(key) -> str:
    """SceneGraph name of a registered render chunk (global chunk key)."""
    return f"{TILE_PREFIX}{key[0]}_{key[1]}"


@dataclass
class BathymetryHandles:
    dem: LocalDem
    grid: TileGrid
    manager: TileManager
    tiles: BathymetryTiles
    renderer: str
    poses: dict     # vehicle name -> VehiclePose


def add_bathymetry(builder, scene_graph: SceneGraph, dem_cfg: DemConfig, frame, *,
                   vehicles=("glider",), max_sensor_range_m: float = 100.0,
                   dem: LocalDem | None = None, illustration: bool = False,
                   vehicle_poses: bool = True, mission_points_ne=None) -> BathymetryHandles:
    """Add the seafloor to a diagram: the VTK renderer, the tile grid and ``BathymetryTiles``
    (inputs ``<vehicle>_state`` left for the caller to connect), and one ``VehiclePose`` per
    vehicle wired to SceneGraph (its ``state`` input also left to connect).

    ``mission_points_ne``: (north, east) points the mission will visit (start positions,
    waypoints); each must lie on the DEM with ``max_sensor_range_m`` to spare, else InputError
    now, before the run (or, with ``dem_cfg.fallback_depth_m``, a flat bottom and a warning).
    ``max_sensor_range_m`` is the longest beam of any range sensor or camera added later.

    After ``Build()`` and creating the Simulator call ``handles.tiles.install(simulator)``.
    """
    if dem is None:
        dem = load_dem(dem_cfg, frame, mission_points_ne)
    if mission_points_ne is not None:
        dem = check_coverage(dem, mission_points_ne, dem_cfg, margin_m=max_sensor_range_m)
    renderer = add_vtk_renderer(scene_graph)
    grid = TileGrid(dem, dem_cfg.tile_m, dem_cfg.overlap_m, dem_cfg.cache_dir,
                    chunk_m=dem_cfg.chunk_m)
    manager = TileManager(grid, keep_n=dem_cfg.keep_tiles,
                          pin_radius_m=max_sensor_range_m + dem_cfg.pin_margin_m,
                          prefetch_m=dem_cfg.prefetch_m)
    tiles = builder.AddSystem(BathymetryTiles(scene_graph, grid, manager, vehicles,
                                              dem_cfg.update_period_s, renderer, illustration))
    poses = {}
    if vehicle_poses:
        for v in vehicles:
            vp = builder.AddSystem(VehiclePose(scene_graph, v))
            builder.Connect(vp.get_output_port(), scene_graph.get_source_pose_port(vp.source_id))
            poses[v] = vp
    return BathymetryHandles(dem, grid, manager, tiles, renderer, poses)


def is_tile_registered(inspector, key) -> bool:
    try:
        inspector.GetGeometryIdByName(inspector.world_frame_id(), Role.kPerception,
                                      tile_name(key))
        return True
    except RuntimeError:
        return False


class ReplayedState(LeafSystem):
    """A plant ``state`` (12) replayed from a function of time, ``fn(t) -> 12 values``: a
    kinematic vehicle for sensor tests, benchmarks and replaying recorded tracks."""

    def __init__(self, fn, name="replay/state"):
        super().__init__()
        self.set_name(name)
        self._fn = fn
        self.DeclareVectorOutputPort("state", 12, self._calc,
                                     prerequisites_of_calc={self.time_ticket()})

    def _calc(self, context, output):
        output.SetFromVector(self._fn(context.get_time()))


def straight_track(start_ned, heading_rad, speed_mps, pitch_rad=0.0, depth_rate_mps=0.0):
    """fn(t) for ReplayedState: constant heading, horizontal speed and depth rate, with a fixed
    attitude (pitch need not match the path, as for a glider flying at an angle of attack).
    Body velocities are the ground velocity rotated into the body frame."""
    p0 = np.asarray(start_ned, float)
    v_n = np.array([speed_mps * math.cos(heading_rad), speed_mps * math.sin(heading_rad),
                    depth_rate_mps])
    v_b = rotation_ned_body(0.0, pitch_rad, heading_rad).T @ v_n

    def fn(t):
        x = np.zeros(12)
        x[0:3] = p0 + t * v_n
        x[4] = pitch_rad
        x[5] = heading_rad
        x[6:9] = v_b
        return x
    return fn


class SeafloorContact(LeafSystem):
    """Bottom-contact detector (issue 3, item 5): a witness function on the clearance
    ``D(n, e) - z - hull_clearance_m`` from the DEM grid (environment.md 7.4: contact uses grid
    queries, not SceneGraph's convex-hull proximity).

    Output ``bottom_clearance_m`` (1): the current clearance (m; +inf over unknown bottom or off
    the DEM). When the clearance crosses zero the Simulator isolates the instant, the contact
    ``(t, n, e, depth, seafloor_depth)`` is appended to ``contacts``, ``on_contact(t, state)``
    (the mission-abort hook) is called, and with ``terminate=True`` the run stops there
    (``AdvanceTo`` returns at the contact time), so a vehicle is never flown through the bottom
    silently. Keeping it physically above the bottom is the plant's business (a contact force or
    constraint); this system is the detector and the hook. Witness isolation needs an
    error-controlled integrator or ``context.SetAccuracy(...)``.
    """

    def __init__(self, dem: LocalDem, hull_clearance_m: float = 0.3, *, terminate: bool = False,
                 on_contact=None, name="glider/seafloor_contact"):
        super().__init__()
        self.set_name(name)
        self.dem = dem
        self.clearance = float(hull_clearance_m)
        self.terminate = terminate
        self.on_contact = on_contact
        self.contacts: list = []
        self._state = self.DeclareVectorInputPort("state", 12)
        self.DeclareVectorOutputPort(
            "bottom_clearance_m", 1,
            lambda c, o: o.SetAtIndex(0, self._clearance(self._state.Eval(c))),
            prerequisites_of_calc={self._state.ticket()})
        from pydrake.systems.framework import PublishEvent, WitnessFunctionDirection
        self._witness = self.MakeWitnessFunction(
            "bottom contact", WitnessFunctionDirection.kPositiveThenNonPositive,
            lambda c: self._clearance(self._state.Eval(c)), PublishEvent(self._touch))

    def _clearance(self, x) -> float:
        d = float(self.dem.depth_at(float(x[0]), float(x[1])))
        if not math.isfinite(d):
            return math.inf
        return d - float(x[2]) - self.clearance

    def DoGetWitnessFunctions(self, context):
        return [self._witness]

    def _touch(self, context, event):
        x = np.array(self._state.Eval(context))
        t = context.get_time()
        self.contacts.append((t, x[0], x[1], x[2], float(self.dem.depth_at(x[0], x[1]))))
        if self.on_contact is not None:
            self.on_contact(t, x)
        if self.terminate:
            return EventStatus.ReachedTermination(self, f"bottom contact at t={t:.1f} s")
        return EventStatus.Succeeded()


def seafloor_depth_ahead(dem: LocalDem, x, period_s: float = 4.0) -> float:
    """The seafloor depth under one vehicle for its plant (the ``seafloor_depth_m`` of
    ``augdrake.layouts.WATER_FIELDS``), held by the vehicle's ocean system
    (``augdrake.systems.ocean.VehicleOcean``) between refreshes every ``period_s``.

    A DEM query per derivative evaluation would cost ~10 us of numpy a few hundred times per
    second of flight; the bottom changes slowly under a glider, so the depth is refreshed every
    ``period_s`` (default 4 s: the altimeter's and the controller's instants, so it adds no
    integrator step boundary). Between refreshes the glider moves a few metres, so the value is
    the shallowest of the bottom under it now and where its velocity over ground (``x``, the
    12-state) takes it by the next refresh: on a slope it touches a little early, never late.
    Unknown bottom (NaN, off the DEM) is no bottom (``NO_BOTTOM``).
    """
    # one conversion to Python floats (numpy scalars cost ~5x more per read and operation)
    n, e, _, phi, th, psi, u, v, w = np.asarray(x, dtype=float)[:9].tolist()
    cf, sf, ct, st = math.cos(phi), math.sin(phi), math.cos(th), math.sin(th)
    cp, sp = math.cos(psi), math.sin(psi)
    # north and east rows of R_NB (Z-Y-X Euler) times the body velocity
    vn = ct * cp * u + (sf * st * cp - cf * sp) * v + (cf * st * cp + sf * sp) * w
    ve = ct * sp * u + (sf * st * sp + cf * cp) * v + (cf * st * sp - sf * cp) * w
    h = float(period_s)
    # two points: Python floats (LocalDem.depth_at's numpy costs ~20x more for so few)
    d = [z for z in (dem.depth_at_point(n, e), dem.depth_at_point(n + h * vn, e + h * ve))
         if math.isfinite(z)]
    return min(d) if d else NO_BOTTOM

