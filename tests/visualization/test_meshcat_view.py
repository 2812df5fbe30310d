"""Meshcat live view and HTML recording: the recorded file holds the vehicles' real paths,
the seafloor and the waypoints; publishing is bounded by wall time, not by steps; the view
never changes the simulation; and it takes a built scenario's MissionHandles."""

import base64
import math
import re
import time

import msgpack
import numpy as np
import pytest
from pydrake.systems.framework import DiagramBuilder

from augdrake.diagrams.visualization import (MeshcatView, ViewTarget, add_meshcat_view,
                                             start_meshcat)
from augdrake.environment.dem import LocalDem
from augdrake.geo import LocalFrame
from augdrake.simconfig import make_simulator
from augdrake.systems.bathymetry import ReplayedState, straight_track
from augdrake.systems.surface_vehicle import add_surface_vehicle
from augdrake.vehicles.surface import SurfaceVehicleConfig, SurfaceWaypoint

FRAME = LocalFrame(41.545, -70.69)
SQUARE = [(600.0, 0.0), (600.0, 600.0), (0.0, 600.0), (0.0, 0.0)]
GLIDER_TRACK = dict(start_ned=[-200.0, 100.0, 0.0], heading_rad=math.radians(30.0),
                    speed_mps=0.35, depth_rate_mps=0.02)


@pytest.fixture(scope="module")
def meshcat():
    return start_meshcat(0)   # localhost, ephemeral port; no browser involved


def sloping_dem():
    n = np.arange(-3000.0, 3000.0 + 1, 25.0)
    D = 30.0 + 0.005 * (n[:, None] + 3000.0) + 0.0 * n[None, :]
    return LocalDem(-3000.0, -3000.0, 25.0, D)


def build(waypoints=SQUARE, max_step=None):
    b = DiagramBuilder()
    wps = [SurfaceWaypoint(*map(float, FRAME.to_latlon(n, e))) for n, e in waypoints]
    asv = add_surface_vehicle(b, SurfaceVehicleConfig(waypoints=wps), FRAME, "asv1")
    fn = straight_track(**GLIDER_TRACK)
    glider = b.AddSystem(ReplayedState(fn, "g1/state"))
    sim = make_simulator(b.Build())
    if max_step is not None:
        sim.get_mutable_integrator().set_maximum_step_size(max_step)
    asv.set_initial_state(sim.get_mutable_context(), 0.0, 0.0)
    targets = [ViewTarget("g1", glider.get_output_port(), "glider"),
               ViewTarget("asv1", asv.state, "asv", asv.waypoints_ne)]
    return sim, asv, fn, targets


def decode(html: str) -> list:
    def ext(code, data):
        if code == 23:
            return np.frombuffer(data, np.float32)
        if code == 22:
            return np.frombuffer(data, np.uint32)
        return data
    return [msgpack.unpackb(base64.b64decode(b), ext_hook=ext, strict_map_key=False)
            for b in re.findall(r'data:application/octet-binary;base64,([A-Za-z0-9+/=]+)', html)]


def objects(msgs, prefix):
    return {m["path"]: m["object"] for m in msgs
            if m.get("type") == "set_object" and m["path"].startswith(prefix)}


def positions(obj):
    return obj["geometries"][0]["data"]["attributes"]["position"]["array"].reshape(-1, 3)


def trail(msgs, name):
    chunks = objects(msgs, f"/augdrake/trails/{name}/")
    pts = [positions(chunks[k]) for k in sorted(chunks)]
    return np.vstack([pts[0]] + [p[1:] for p in pts[1:]]), chunks


def test_recorded_html_holds_the_vehicle_paths_seafloor_and_waypoints(meshcat, tmp_path):
    sim, asv, fn, targets = build()
    k = 5.0
    view = MeshcatView(meshcat, targets, sloping_dem(), record=True, sample_period_s=10.0,
                       record_speedup=60.0, vertical_exaggeration=k, view_tile_m=1000.0,
                       view_radius_m=800.0)
    sim.set_monitor(view.wrap())
    sim.Initialize()
    sim.AdvanceTo(2000.0)
    out = view.finish(sim.get_context(), tmp_path / "run.html")
    html = out.read_text()
    assert 'src="http' not in html          # self-contained: opens without a network
    msgs = decode(html)

    # The glider's trail: every point is on its true straight, descending track.
    g, chunks = trail(msgs, "g1")
    assert len(chunks) >= 3 and not objects(msgs, "/augdrake/trails/g1/tail")
    e, n, up = g[:, 0], g[:, 1], g[:, 2]
    s0, hdg = GLIDER_TRACK["start_ned"], GLIDER_TRACK["heading_rad"]
    t = (n - s0[0]) / (GLIDER_TRACK["speed_mps"] * math.cos(hdg))
    np.testing.assert_allclose(e, s0[1] + GLIDER_TRACK["speed_mps"] * math.sin(hdg) * t,
                               atol=2e-3)
    np.testing.assert_allclose(-up / k, GLIDER_TRACK["depth_rate_mps"] * t, atol=2e-3)
    assert t[0] == pytest.approx(0.0, abs=1e-2) and t[-1] == pytest.approx(2000.0, abs=1e-1)
    assert np.all(np.diff(t) > 0) and len(t) >= 2000.0 / 10.0 - 5

    # The ASV's trail visits its four waypoints and ends where the ASV is.
    a, _ = trail(msgs, "asv1")
    for wn, we in SQUARE:
        assert np.min(np.hypot(a[:, 1] - wn, a[:, 0] - we)) < 25.0
    x_end = asv.state.Eval(asv.system.GetMyContextFromRoot(sim.get_context()))
    np.testing.assert_allclose(a[-1], [x_end[1], x_end[0], 0.0], atol=1e-3)
    assert np.all(a[:, 2] == 0.0)
    assert len(objects(msgs, "/augdrake/waypoints/asv1/")) == len(SQUARE) + 1   # + route

    # Animation: one pose track per vehicle, one key per sample, ending at the final pose;
    # each trail chunk becomes visible in order.
    anim = next(m for m in msgs if m.get("type") == "set_animation")["animations"]
    by_path = {x["path"]: x["clip"] for x in anim}
    clip = by_path["/augdrake/vehicles/g1"]
    pos = next(tr for tr in clip["tracks"] if tr["name"] == ".position")["keys"]
    assert len(pos) == view.sample_count
    last = np.array(pos[-1]["value"])
    x_g = fn(2000.0)
    np.testing.assert_allclose(last, [x_g[1], x_g[0], -k * x_g[2]], atol=1e-6)
    assert clip["fps"] == pytest.approx(60.0 / 10.0)
    shown = [next(tr for tr in by_path[p]["tracks"] if tr["name"] == ".visible")["keys"][-1]
             ["time"] for p in sorted(chunks)]
    assert shown == sorted(shown) and shown[-1] <= pos[-1]["time"]

    # Seafloor tiles: the sloping DEM under the vehicles, depth exaggerated k times.
    tiles = objects(msgs, "/augdrake/seafloor/")
    assert tiles
    v = np.vstack([positions(o) for o in tiles.values()])
    np.testing.assert_allclose(-v[:, 2] / k, 30.0 + 0.005 * (v[:, 1] + 3000.0), atol=1e-3)
    for p in (g[-1], a[-1]):
        assert np.any(np.hypot(v[:, 0] - p[0], v[:, 1] - p[1]) < 60.0)


def test_publishes_bounded_by_wall_time_not_steps(meshcat):
    sim, _, _, targets = build(max_step=0.1)
    rate = 200.0
    sim.set_target_realtime_rate(rate)
    view = MeshcatView(meshcat, targets, None, publish_period_s=0.5)
    calls = [0]

    def logger(ctx):
        calls[0] += 1

    sim.set_monitor(view.wrap(logger))
    w0 = time.perf_counter()
    sim.Initialize()
    sim.AdvanceTo(500.0)
    wall = time.perf_counter() - w0
    view.finish(sim.get_context())
    steps = sim.get_num_steps_taken()
    assert calls[0] >= steps >= 4000
    # The first publish, at most one per 0.5 s of wall time, and the final one: a bound no
    # machine load can break (a slower run only has more wall time), and a few publishes, not
    # one per step. How fast the paced run goes is Drake's Simulator's business, not asserted.
    assert 2 <= view.publish_count <= wall / 0.5 + 2
    assert view.publish_count < steps / 100
    assert view.sample_count == pytest.approx(500.0 / 10.0, abs=2)
    assert meshcat.GetRealtimeRate() > 0.0      # reported (its value is a wall-clock measure)


def test_the_view_does_not_change_the_simulation(meshcat):
    finals = []
    for with_view in (False, True):
        sim, asv, _, targets = build()
        if with_view:
            view = MeshcatView(meshcat, targets, sloping_dem(), record=True,
                               publish_period_s=1e-3)
            sim.set_monitor(view.wrap())
        sim.Initialize()
        sim.AdvanceTo(1500.0)
        finals.append((sim.get_num_steps_taken(),
                       sim.get_context().get_continuous_state_vector().CopyToVector()))
    assert finals[0][0] == finals[1][0]
    np.testing.assert_array_equal(finals[0][1], finals[1][1])


def test_tiles_follow_the_vehicles(meshcat):
    sim, asv, _, targets = build(waypoints=[(0.0, 2800.0)])
    view = MeshcatView(meshcat, targets[1:], sloping_dem(), publish_period_s=1e-3,
                       view_tile_m=500.0, view_radius_m=400.0)
    sim.set_monitor(view.wrap())
    sim.Initialize()
    sim.AdvanceTo(60.0)
    first = set(view._tiles)
    sim.AdvanceTo(2400.0)
    view.finish(sim.get_context())
    # Start tiles near (0, 0) were evicted; tiles near the ASV and its waypoint are kept.
    assert (0, 0) in first and (0, 0) not in view._tiles and (0, 5) in view._tiles
    assert view.tile_loads > len(first)
    with pytest.raises(ValueError, match="record=True"):
        view.finish(sim.get_context(), "x.html")


def test_view_of_a_built_scenario(meshcat, tmp_path):
    from augdrake.diagrams.mission import build_mission_diagram, labelled_mission_points
    from augdrake.scenario import load_scenario

    scn = load_scenario()   # the built-in default: a Slocum mission over the Woods Hole DEM
    diagram, mh = build_mission_diagram(scn)
    sim = make_simulator(diagram)
    view = add_meshcat_view(mh, meshcat, record=True)
    mh.install(sim, view.wrap())
    sim.Initialize()
    sim.AdvanceTo(120.0)
    path = view.finish(sim.get_context(), tmp_path / "default.html")
    (tg,) = view.targets
    assert tg.name == "glider1" and tg.kind == "glider"
    # Its waypoints are the mission's lat/lon waypoints (the start position is the other point).
    pts = [(n, e) for _, n, e in labelled_mission_points(scn, mh.frame,
                                                         {"glider1": (0.0, 0.0)})[1:]]
    np.testing.assert_allclose(tg.waypoints_ne, pts)
    msgs = decode(path.read_text())
    assert objects(msgs, "/augdrake/seafloor/") and view.dem is mh.bathymetry.dem
    g, _ = trail(msgs, "glider1")
    assert g[0, :2] == pytest.approx([0.0, 0.0], abs=1e-3)
    # Drawn to the field vehicle's dimensions (1.5 m hull of 0.105 m radius, 0.012 m^2 fin)
    # at the view's 10x: a hull cylinder with wings and a fin, not a blob.
    parts = {k.rsplit("/", 1)[1]: o["geometries"][0]
             for k, o in objects(msgs, "/augdrake/vehicles/glider1/").items()}
    assert {"hull", "nose", "wings", "fin"} <= set(parts)
    hull = parts["hull"]
    assert hull["type"] == "CylinderGeometry" and hull["radiusTop"] == pytest.approx(1.05)
    assert hull["height"] == pytest.approx(15.0)
    assert parts["wings"]["height"] == pytest.approx(0.67 * 15.0)           # the span
    fin = parts["fin"]
    assert fin["width"] * fin["depth"] == pytest.approx(0.012 * 100.0)      # area x 10^2
    # The camera looks at the glider (at its start, the surface), from ~120 m (8 lengths)
    eye, target = view.camera
    np.testing.assert_allclose(target, [0.0, 0.0, 0.0], atol=1e-6)
    assert 100.0 < np.linalg.norm(eye - target) < 130.0 and eye[2] > 0.0


def test_targets_from_ports_and_surface_vehicle_handles():
    from augdrake.diagrams.visualization import view_targets
    b = DiagramBuilder()
    wps = [SurfaceWaypoint(*map(float, FRAME.to_latlon(n, e))) for n, e in SQUARE]
    asv = add_surface_vehicle(b, SurfaceVehicleConfig(waypoints=wps), FRAME, "asv1")
    g = b.AddSystem(ReplayedState(straight_track(**GLIDER_TRACK), "g1/state"))
    tg = view_targets({"asv1": asv, "g1": g.get_output_port()})
    assert [(t.name, t.kind) for t in tg] == [("asv1", "asv"), ("g1", "glider")]
    np.testing.assert_allclose(tg[0].waypoints_ne, SQUARE, atol=1e-6)
    assert tg[1].waypoints_ne is None
    with pytest.raises(TypeError, match="cannot draw"):
        view_targets({"x": 3.0})
