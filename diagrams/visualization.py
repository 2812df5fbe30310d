"""Live 3-D view of a run in Meshcat, and the same run as a self-contained HTML animation.

Why not ``MeshcatVisualizer``: it publishes on a periodic event in *simulated* time (default
1/64 s), and every periodic event ends an integrator step; a glider run that takes 5-10 s steps
would be slowed ~30x just to draw frames nobody can see at 10 000x real time. This view is
driven from the Simulator's monitor (called after every step, no events of its own), so the
integrator never notices it:

- every ``sample_period_s`` of *simulated* time it reads each vehicle's ``state`` (one Eval per
  vehicle) and appends a trail point; when recording, that sample is also a frame of the
  animation (``time_in_recording = t / record_speedup``), so the recording is evenly spaced in
  simulated time whatever the wall clock did;
- every ``publish_period_s`` of *wall* time (default 0.5 s) it sends the current poses, the new
  part of the trails and the seafloor tiles around the vehicles to the browser. The number of
  publishes is bounded by wall time / period (+ the first and the last), not by steps.

Real-time pacing is the Simulator's own ``set_target_realtime_rate`` (``--realtime X``).

Scene, in Drake's world frame (ENU, through ``systems.bathymetry.ned_to_world``): each vehicle a
simple shape (glider: hull, wings, fin; ASV: hull and mast) drawn ``vehicle_scale`` times life
size and oriented by its state; trails; the waypoints of each vehicle; and the DEM as coloured
surface tiles (``view_tile_m`` squares at a decimated resolution) kept around the vehicles and
waypoints, loaded and evicted as they move (like the SceneGraph tiles, but for the eye).
Depths are drawn ``vertical_exaggeration`` times deeper, because a 20 m deep bay 3 km across is
flat to the eye; horizontal positions are true.

Trails are sent in chunks of ``trail_chunk_points`` samples, each a fixed line object, plus a
short live tail; in the recording each chunk becomes visible at its end time, so the animation
draws the tracks as it plays.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from pydrake.geometry import (Box, Cylinder, Meshcat, MeshcatAnimation, MeshcatParams,
                              Rgba, Sphere)
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.systems.framework import EventStatus, OutputPort

from augdrake.environment.dem import LocalDem
from augdrake.environment.tiles import mesh_arrays
from augdrake.systems.bathymetry import ned_to_world

ROOT = "/augdrake"
GLIDER_COLORS = [(1.0, 0.85, 0.1), (0.95, 0.3, 0.75), (0.2, 0.85, 0.95), (0.5, 0.95, 0.3),
                 (0.7, 0.5, 1.0), (1.0, 0.55, 0.45)]
ASV_COLORS = [(1.0, 0.45, 0.05), (0.9, 0.15, 0.15)]
_SHALLOW = np.array([0.86, 0.80, 0.58])
_DEEP = np.array([0.18, 0.32, 0.62])


@dataclass
class ViewTarget:
    """One vehicle to draw: its 12-state output port, its kind and its waypoints (NED n, e)."""
    name: str
    state: OutputPort
    kind: str = "glider"                 # "glider" | "asv"
    waypoints_ne: np.ndarray | None = None
    params: object = None                # VehicleParams: the glider drawn to its dimensions


def start_meshcat(port: int | None = None) -> Meshcat:
    """A Meshcat server on localhost only (headless machines, CI): nothing opens a browser."""
    params = MeshcatParams()
    params.host = "localhost"
    if port is not None:
        params.port = port
    return Meshcat(params)


def _slocum_waypoints(h, frame):
    from augdrake.scenario import load_slocum_mission
    pts = [frame.to_ne(w.lat_deg, w.lon_deg)
           for b in load_slocum_mission(h.entry.mission.slocum).behaviors
           for w in b.waypoints if w.units == 2]
    return np.array([(float(n), float(e)) for n, e in pts]).reshape(-1, 2)


def view_targets(parts) -> list[ViewTarget]:
    """ViewTargets from ``MissionHandles`` (``.vehicles`` and, if present,
    ``.surface_vehicles``), a dict ``name -> VehicleHandles | SurfaceVehiclePorts | OutputPort``,
    or a list of ViewTarget."""
    if isinstance(parts, (list, tuple)):
        return list(parts)
    frame = getattr(parts, "frame", None)
    groups = []
    if isinstance(parts, dict):
        groups.append(parts)
    else:
        groups.append(getattr(parts, "vehicles", {}) or {})
        groups.append(getattr(parts, "surface_vehicles", {}) or {})
    out = []
    for group in groups:
        for name, h in group.items():
            if hasattr(getattr(h, "ports", None), "waypoints_ne"):  # mission.SurfaceHandles
                h = h.ports
            if isinstance(h, ViewTarget):
                out.append(h)
            elif isinstance(h, OutputPort):
                out.append(ViewTarget(name, h))
            elif hasattr(h, "glider"):          # diagrams.mission.VehicleHandles
                wps = None
                if frame is not None and getattr(h, "kind", None) == "slocum":
                    wps = _slocum_waypoints(h, frame)
                out.append(ViewTarget(name, h.glider.state, "glider", wps, h.glider.params))
            elif hasattr(h, "waypoints_ne"):    # systems.surface_vehicle.SurfaceVehiclePorts
                wps = h.waypoints_ne if len(h.waypoints_ne) else None
                out.append(ViewTarget(name, h.state, "asv", wps))
            else:
                raise TypeError(f"{name}: cannot draw {type(h).__name__} (give a ViewTarget)")
    return out


@dataclass
class GliderShape:
    """What is drawn of a glider (m, body frame x forward): the hull from the vehicle file,
    wings and fin in a Slocum's proportions (a 1.5 m hull carries ~1 m of wing span)."""
    length: float
    radius: float
    wing_span: float
    wing_chord: float
    wing_x: float
    fin_height: float
    fin_chord: float
    fin_x: float


def glider_shape(params=None) -> GliderShape:
    L, r = 1.5, 0.105                        # a shallow Slocum when no vehicle file is given
    fin_area, fin_x = 0.012, -0.7
    if params is not None:
        L, r = params.hull.length_m, params.hull.radius_m
        fin_area, fin_x = params.fin.area_m2, params.fin.x_m
    fin_h = math.sqrt(2.0 * fin_area)        # a fin twice as tall as its chord
    return GliderShape(L, r, wing_span=0.67 * L, wing_chord=0.1 * L, wing_x=-0.15 * L,
                       fin_height=fin_h, fin_chord=fin_area / fin_h, fin_x=fin_x)


def _rgba(c, a=1.0):
    return Rgba(c[0], c[1], c[2], a)


class MeshcatView:
    """Draws vehicles, trails, waypoints and seafloor tiles from the Simulator's monitor.

    Use: ``view = MeshcatView(meshcat, targets, dem)``; give the simulator
    ``view.wrap(your_monitor)`` as monitor (or call ``view.monitor(root_context)`` from yours);
    after the run ``view.finish(root_context, html_path)``.
    """

    def __init__(self, meshcat: Meshcat, targets, dem: LocalDem | None = None, *,
                 publish_period_s: float = 0.5, sample_period_s: float = 10.0,
                 record: bool = False, record_speedup: float = 60.0,
                 vertical_exaggeration: float = 5.0, vehicle_scale: float = 10.0,
                 trail_chunk_points: int = 25, view_tile_m: float = 1000.0,
                 view_radius_m: float = 1500.0, tile_points: int = 50, max_tiles: int = 64,
                 clock=time.perf_counter):
        if publish_period_s <= 0 or sample_period_s <= 0 or record_speedup <= 0:
            raise ValueError("publish_period_s, sample_period_s and record_speedup must be > 0")
        self.meshcat = meshcat
        self.targets = view_targets(targets)
        self.dem = dem
        self.publish_period = float(publish_period_s)
        self.sample_period = float(sample_period_s)
        self.record = bool(record)
        self.speedup = float(record_speedup)
        self.k_z = float(vertical_exaggeration)
        self.scale = float(vehicle_scale)
        self.chunk = max(2, int(trail_chunk_points))
        self.tile_m = float(view_tile_m)
        self.radius = float(view_radius_m)
        self.max_tiles = int(max_tiles)
        self.clock = clock
        self.publish_count = 0
        self.sample_count = 0
        self.tile_loads = 0
        self._ctx_cache = (None, None)
        self._next_sample = -math.inf
        self._last_sample_t = -math.inf
        self._last_wall = None
        self._last_pub_t = None
        self._trails = {t.name: [] for t in self.targets}      # [k, 3] world points
        self._chunk_start = {t.name: 0 for t in self.targets}
        self._chunks = {t.name: 0 for t in self.targets}
        self._poses = {}                                      # name -> latest X_WB (drawn)
        self._tiles: set = set()
        self._colors = {}
        self._camera_set = False
        self.camera = None                  # (eye, target) in the world frame once aimed
        if dem is not None:
            step = max(1, int(round(self.tile_m / max(tile_points, 2) / dem.res)))
            self._step = step
        self._depth_range = None     # colour scale, set from the first area shown
        if self.record:
            # One recorded frame per sample; recorded calls are not also sent live (the live
            # view has its own wall-clock publishes).
            meshcat.StartRecording(self.speedup / self.sample_period, False)
        self._setup_scene()

    # ---- scene objects

    def _setup_scene(self):
        mc = self.meshcat
        mc.Delete(ROOT)
        cam = Meshcat.PerspectiveCamera()
        cam.fov, cam.near, cam.far = 50.0, 0.5, 2.0e5   # km-scale scene (default far is 100 m)
        mc.SetCamera(cam)
        # Meshcat's point lights sit a few metres from the origin and decay with distance, so a
        # km-wide seafloor would only see the dim ambient light: lean on the non-decaying ones.
        mc.SetProperty("/Lights/AmbientLight/<object>", "intensity", 1.0)
        mc.SetProperty("/Lights/FillLight/<object>", "intensity", 1.5)
        s = self.scale
        ng = na = 0
        for t in self.targets:
            if t.kind == "asv":
                c = ASV_COLORS[na % len(ASV_COLORS)]
                na += 1
            else:
                c = GLIDER_COLORS[ng % len(GLIDER_COLORS)]
                ng += 1
            self._colors[t.name] = c
            base = f"{ROOT}/vehicles/{t.name}"
            # Shapes in the body frame (FRD: x forward, z down), so the state's attitude applies.
            if t.kind == "asv":
                mc.SetObject(f"{base}/hull", Box(4.0 * s, 2.0 * s, 0.8 * s), _rgba(c))
                mc.SetTransform(f"{base}/hull", RigidTransform([0.0, 0.0, -0.2 * s]))
                mc.SetObject(f"{base}/mast", Cylinder(0.08 * s, 2.0 * s), _rgba((0.9, 0.9, 0.9)))
                mc.SetTransform(f"{base}/mast", RigidTransform([-0.5 * s, 0.0, -1.4 * s]))
            else:
                self._draw_glider(base, glider_shape(t.params), c)
            if t.waypoints_ne is not None and len(t.waypoints_ne):
                wp = np.asarray(t.waypoints_ne, float)
                pts = np.column_stack([wp[:, 1], wp[:, 0], np.zeros(len(wp))])
                for i, p in enumerate(pts):
                    path = f"{ROOT}/waypoints/{t.name}/{i}"
                    mc.SetObject(path, Sphere(1.0 * s), _rgba(c, 0.8))
                    mc.SetTransform(path, RigidTransform(p))
                if len(pts) > 1:
                    mc.SetLine(f"{ROOT}/waypoints/{t.name}/route", pts.T.copy(), 1.0,
                               _rgba(c, 0.5))

    def _draw_glider(self, base: str, g: "GliderShape", c):
        """Hull cylinder with a rounded nose, swept-looking wings and the fin, in the body
        frame, ``vehicle_scale`` times life size: a glider at any zoom, not a blob."""
        mc, s = self.meshcat, self.scale
        along_x = RotationMatrix.MakeYRotation(math.pi / 2)
        dark = _rgba((0.12, 0.12, 0.14))
        mc.SetObject(f"{base}/hull", Cylinder(g.radius * s, g.length * s), _rgba(c))
        mc.SetTransform(f"{base}/hull", RigidTransform(along_x, [0.0, 0.0, 0.0]))
        mc.SetObject(f"{base}/nose", Sphere(g.radius * s), _rgba(c))
        mc.SetTransform(f"{base}/nose", RigidTransform([0.5 * g.length * s, 0.0, 0.0]))
        mc.SetObject(f"{base}/tail", Sphere(0.8 * g.radius * s), dark)
        mc.SetTransform(f"{base}/tail", RigidTransform([-0.5 * g.length * s, 0.0, 0.0]))
        mc.SetObject(f"{base}/wings", Box(g.wing_chord * s, g.wing_span * s,
                                          0.1 * g.radius * s), dark)
        mc.SetTransform(f"{base}/wings", RigidTransform([g.wing_x * s, 0.0, 0.0]))
        mc.SetObject(f"{base}/fin", Box(g.fin_chord * s, 0.1 * g.radius * s,
                                        g.fin_height * s), dark)
        # FRD: the fin stands above the hull (z up is negative)
        mc.SetTransform(f"{base}/fin", RigidTransform(
            [g.fin_x * s, 0.0, -(g.radius + 0.5 * g.fin_height) * s]))

    def _world(self, x) -> RigidTransform:
        X = ned_to_world(x)
        p = X.translation()
        return RigidTransform(X.rotation(), [p[0], p[1], p[2] * self.k_z])

    # ---- seafloor tiles around the vehicles

    def _wanted_tiles(self, points_ne) -> list:
        T, R = self.tile_m, self.radius
        want = {}
        for n, e in points_ne:
            for ti in range(math.floor((n - R) / T), math.floor((n + R) / T) + 1):
                for tj in range(math.floor((e - R) / T), math.floor((e + R) / T) + 1):
                    dn = max(ti * T - n, 0.0, n - (ti + 1) * T)
                    de = max(tj * T - e, 0.0, e - (tj + 1) * T)
                    d = math.hypot(dn, de)
                    if d <= R:
                        want[(ti, tj)] = min(want.get((ti, tj), math.inf), d)
        return sorted(want, key=want.get)[: self.max_tiles]

    def _local_depth_range(self, pts):
        """2-98 % depth range of the DEM around the mission area, so the colours resolve the
        bottom the vehicles fly over rather than the deepest channel of a big grid."""
        d, R = self.dem, self.radius
        p = np.array(pts, float).reshape(-1, 2)
        i0, i1 = (np.array([p[:, 0].min() - R, p[:, 0].max() + R]) - d.north0) / d.res
        j0, j1 = (np.array([p[:, 1].min() - R, p[:, 1].max() + R]) - d.east0) / d.res
        sub = d.subgrid(int(i0), int(i1) + 1, int(j0), int(j1) + 1).depth
        finite = sub[np.isfinite(sub)]
        if finite.size < 2:
            return (0.0, 1.0)
        lo, hi = np.percentile(finite, [2.0, 98.0])
        return float(lo), float(max(hi, lo + 1.0))

    def _tile_mesh(self, key):
        d, T, step = self.dem, self.tile_m, self._step
        r = d.res * step
        H, W = d.depth.shape
        i0 = max(0, math.floor((key[0] * T - d.north0) / r)) * step
        i1 = min(H - 1, math.ceil(((key[0] + 1) * T - d.north0) / r) * step)
        j0 = max(0, math.floor((key[1] * T - d.east0) / r)) * step
        j1 = min(W - 1, math.ceil(((key[1] + 1) * T - d.east0) / r) * step)
        if i1 - i0 < step or j1 - j0 < step:
            return None
        sub = LocalDem(d.north0 + i0 * d.res, d.east0 + j0 * d.res, r,
                       np.ascontiguousarray(d.depth[i0:i1 + 1:step, j0:j1 + 1:step]))
        m = mesh_arrays(sub)
        if m is None:
            return None
        verts, _, tris = m
        lo, hi = self._depth_range
        f = np.clip((-verts[:, 2] - lo) / max(hi - lo, 1e-9), 0.0, 1.0)[:, None]
        colors = (1.0 - f) * _SHALLOW + f * _DEEP
        verts = verts.copy()
        verts[:, 2] *= self.k_z
        return verts, tris, colors

    def _update_tiles(self, vehicle_ne):
        if self.dem is None:
            return
        pts = list(vehicle_ne)
        for t in self.targets:
            if t.waypoints_ne is not None:
                pts.extend((float(n), float(e)) for n, e in t.waypoints_ne)
        if self._depth_range is None:
            self._depth_range = self._local_depth_range(pts)
        want = set(self._wanted_tiles(pts))
        for key in self._tiles - want:
            self.meshcat.Delete(f"{ROOT}/seafloor/{key[0]}_{key[1]}")
        for key in want - self._tiles:
            m = self._tile_mesh(key)
            if m is not None:
                v, tr, c = m
                self.meshcat.SetTriangleColorMesh(
                    f"{ROOT}/seafloor/{key[0]}_{key[1]}", v.T.copy(),
                    tr.T.astype(np.int32).copy(), c.T.copy())
                self.tile_loads += 1
        self._tiles = want

    # ---- run-time

    def _contexts(self, root):
        key, ctxs = self._ctx_cache
        if key is not root:
            ctxs = [t.state.get_system().GetMyContextFromRoot(root) for t in self.targets]
            self._ctx_cache = (root, ctxs)
        return ctxs

    def _states(self, root):
        return [np.array(t.state.Eval(c)) for t, c in zip(self.targets, self._contexts(root))]

    def sample(self, root):
        """Append a trail point (and a recorded frame) for every vehicle at the current time."""
        t = root.get_time()
        self.sample_count += 1
        self._last_sample_t = t
        for tg, x in zip(self.targets, self._states(root)):
            X = self._world(x)
            self._poses[tg.name] = X
            trail = self._trails[tg.name]
            trail.append(X.translation().copy())
            if self.record:
                self.meshcat.SetTransform(f"{ROOT}/vehicles/{tg.name}", X, t / self.speedup)
            if len(trail) - self._chunk_start[tg.name] >= self.chunk:
                self._close_chunk(tg.name, t)

    def _close_chunk(self, name, t):
        start, trail = self._chunk_start[name], self._trails[name]
        if len(trail) - start < 2:
            return
        k = self._chunks[name]
        path = f"{ROOT}/trails/{name}/{k:05d}"
        self.meshcat.SetLine(path, np.array(trail[start:]).T.copy(), 2.0,
                             _rgba(self._colors[name]))
        if self.record:
            self.meshcat.SetProperty(path, "visible", False, 0.0)
            self.meshcat.SetProperty(path, "visible", True, t / self.speedup)
        self._chunks[name] = k + 1
        self._chunk_start[name] = len(trail) - 1     # chunks share their end points

    def publish(self, root):
        """Send the current poses, trail tails and tiles to the browser (live view)."""
        mc = self.meshcat
        t = root.get_time()
        now = self.clock()
        states = self._states(root)
        for tg, x in zip(self.targets, states):
            X = self._world(x)
            mc.SetTransform(f"{ROOT}/vehicles/{tg.name}", X)
            trail = self._trails[tg.name]
            tail = trail[self._chunk_start[tg.name]:] + [X.translation()]
            if len(tail) >= 2:
                mc.SetLine(f"{ROOT}/trails/{tg.name}/tail", np.array(tail).T.copy(), 2.0,
                           _rgba(self._colors[tg.name]))
        self._update_tiles([(float(x[0]), float(x[1])) for x in states])
        if not self._camera_set and states:
            self._aim_camera(states)
        if self._last_wall is not None and now > self._last_wall:
            mc.SetRealtimeRate((t - self._last_pub_t) / (now - self._last_wall))
        mc.SetSimulationTime(t)
        self._last_wall, self._last_pub_t = now, t
        self.publish_count += 1

    def _aim_camera(self, states):
        """Look at the first vehicle from behind, above and to port, about eight drawn
        lengths away: the vehicle fills part of the view; scroll out for the tracks."""
        x = states[0]
        target = self._world(x).translation()
        psi = float(x[5])
        size = 8.0 * self.scale * glider_shape(self.targets[0].params).length
        # behind the heading, a little to port, above: world ENU (east, north, up)
        back = np.array([-math.sin(psi), -math.cos(psi), 0.0])
        port = np.array([-math.cos(psi), math.sin(psi), 0.0])
        eye = target + size * (0.8 * back + 0.35 * port + np.array([0.0, 0.0, 0.45]))
        self.meshcat.SetCameraPose(eye, target)
        self.camera = (eye, target)
        self._camera_set = True

    def monitor(self, root) -> EventStatus:
        """Call after every step (a Simulator monitor): samples on simulated time, publishes
        on wall time."""
        t = root.get_time()
        if t >= self._next_sample:
            self.sample(root)
            # On a fixed grid (the first step end at or after each multiple of the period), so
            # the samples do not drift late by a step each time.
            self._next_sample = (math.floor(t / self.sample_period) + 1) * self.sample_period
        if self._last_wall is None or self.clock() - self._last_wall >= self.publish_period:
            self.publish(root)
        return EventStatus.Succeeded()

    def wrap(self, monitor=None):
        """A Simulator monitor: ``monitor`` (e.g. the run's logger) first, then the view."""
        def chained(root):
            if monitor is not None:
                st = monitor(root)
                if st is not None and st.severity() in (EventStatus.Severity.kReachedTermination,
                                                        EventStatus.Severity.kFailed):
                    return st
            return self.monitor(root)
        return chained

    def finish(self, root, html_path: str | Path | None = None) -> Path | None:
        """Last sample and publish; with recording, publish the animation and (if asked)
        write the self-contained HTML file. Returns its path."""
        t = root.get_time()
        if self.sample_count == 0 or t > self._last_sample_t:
            self.sample(root)
        for tg in self.targets:
            self._close_chunk(tg.name, t)
        self.publish(root)
        for tg in self.targets:
            self.meshcat.Delete(f"{ROOT}/trails/{tg.name}/tail")   # the chunks now cover it
        if not self.record:
            if html_path is not None:
                raise ValueError("html_path needs a view made with record=True")
            return None
        mc = self.meshcat
        mc.StopRecording()
        rec = mc.get_mutable_recording()
        rec.set_loop_mode(MeshcatAnimation.LoopMode.kLoopRepeat)
        mc.PublishRecording()
        if html_path is None:
            return None
        path = Path(html_path)
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(mc.StaticHtml())
        return path

    def trail_ned(self, name) -> np.ndarray:
        """The sampled track of one vehicle, NED [k, 3] (depth without exaggeration)."""
        p = np.array(self._trails[name]).reshape(-1, 3)
        return np.column_stack([p[:, 1], p[:, 0], -p[:, 2] / self.k_z])


def add_meshcat_view(parts, meshcat: Meshcat | None = None, *, dem: LocalDem | None = None,
                     record: bool = False, **options) -> MeshcatView:
    """A MeshcatView of a built mission: ``parts`` is ``MissionHandles`` (vehicles, their
    Slocum waypoints and the bathymetry DEM are taken from it) or anything
    :func:`view_targets` accepts. ``meshcat=None`` starts a server on localhost (see
    ``view.meshcat.web_url()``). ``options`` go to :class:`MeshcatView`.

    Nothing is added to the diagram: hook ``view.wrap(monitor)`` into the Simulator and call
    ``view.finish(root_context, html_path)`` after the run."""
    if dem is None:
        bathy = getattr(parts, "bathymetry", None)
        dem = getattr(bathy, "dem", None)
    if meshcat is None:
        meshcat = start_meshcat()
    return MeshcatView(meshcat, view_targets(parts), dem, record=record, **options)
