"""The ray-cast altimeter and DVL (augdrake.environment.raycast) against the depth render of the
same registered meshes, against exact geometry, and compiled against the Python path."""

import math
import re
import sys
from pathlib import Path

import numpy as np
import pytest
from pydrake.geometry import SceneGraph
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource

from augdrake.environment import raycast
from augdrake.environment.dem import DEFAULT_ORIGIN, DemConfig, LocalDem, load_dem
from augdrake.environment.tiles import TileGrid, mesh_arrays, mesh_surface
from augdrake.geo import LocalFrame
from augdrake.physics import compiled
from augdrake.systems.bathymetry import ReplayedState, add_bathymetry, straight_track
from augdrake.systems.range_sensors import AltimeterConfig, DvlConfig

sys.path.insert(0, str(Path(__file__).parent))
from sensor_rig import add_sensor_suite, read  # noqa: E402

FRAME = LocalFrame(*DEFAULT_ORIGIN)


class Scene:
    """Seafloor tiles registered around ``x0`` (a fixed vehicle), an altimeter and a DVL
    in a NavigationSuite connected to SceneGraph (``sensors``: their plain objects), and the
    QueryObject (``queries``: one per sensor)."""

    def __init__(self, cfg, x0, dem=None):
        b = DiagramBuilder()
        sg = b.AddSystem(SceneGraph())
        self.h = add_bathymetry(b, sg, cfg, FRAME, dem=dem, max_sensor_range_m=100.0)
        src = b.AddSystem(ConstantVectorSource(np.asarray(x0, float)))
        b.Connect(src.get_output_port(), self.h.tiles.get_input_port(0))
        b.Connect(src.get_output_port(), self.h.poses["glider"].get_input_port())
        self.suite = add_sensor_suite(
            b, src.get_output_port(), self.h.grid, query=sg.get_query_output_port(),
            altimeter=AltimeterConfig(sigma_m=0, sigma_fraction=0, dropout=0),
            dvl=DvlConfig(sigma_mps=0))
        self.sensors = [self.suite.altimeter, self.suite.dvl]
        self.sim = Simulator(b.Build())
        self.h.tiles.install(self.sim)
        self.queries = [self.query()] * 2

    def query(self):
        return self.suite.GetInputPort("query_object").Eval(
            self.suite.GetMyContextFromRoot(self.sim.get_context()))


def random_state(rng, n, e, depth_lo, depth_hi, spread=40.0):
    x = np.zeros(12)
    x[0:3] = n + rng.uniform(-spread, spread), e + rng.uniform(-spread, spread), \
        rng.uniform(depth_lo, depth_hi)
    x[3:6] = rng.uniform(-0.5, 0.5), rng.uniform(-0.8, 0.6), rng.uniform(-math.pi, math.pi)
    return x


def grazing_angle(grid, keys, origin_ned, dir_ned, r) -> float:
    """Angle (rad) between the beam and the mesh triangle it hits at range r."""
    p = origin_ned + r * dir_ned
    x, y = p[1], p[0]                            # ENU
    for k in keys:
        s = grid.chunk_surface(k)
        if s is None or not (s.x[0] <= x <= s.x[-1] and s.y[0] <= y <= s.y[-1]):
            continue
        j = min(int(np.searchsorted(s.x, x, "right")) - 1, len(s.x) - 2)
        i = min(int(np.searchsorted(s.y, y, "right")) - 1, len(s.y) - 2)
        z = s.z[i:i + 2, j:j + 2]
        if not np.isfinite(z).all():
            continue
        a = np.array([s.x[j], s.y[i], z[0, 0]])
        b = np.array([s.x[j + 1], s.y[i], z[0, 1]])
        c = np.array([s.x[j], s.y[i + 1], z[1, 0]])
        d = np.array([s.x[j + 1], s.y[i + 1], z[1, 1]])
        u, v = (x - a[0]) / (b[0] - a[0]), (y - a[1]) / (c[1] - a[1])
        nrm = np.cross(b - a, d - a) if u >= v else np.cross(d - a, c - a)
        d_enu = np.array([dir_ned[1], dir_ned[0], -dir_ned[2]])
        return math.asin(abs(nrm @ d_enu) / np.linalg.norm(nrm))
    return math.nan


def compare_to_render(scene, rng, n, e, depth_lo, depth_hi, poses=120, spread=40.0):
    """|ray cast - render| per beam over random poses of both sensors; the two see no return at
    the same beams except within 1 mm of a range limit. Returns (max difference where the beam
    meets the seafloor at more than 5 deg, max difference x sin(grazing angle) over all beams:
    how far from the exact mesh the rendered point lies across the beam, number of returns)."""
    from augdrake.systems.bathymetry import rotation_ned_body
    worst, worst_normal, count = 0.0, 0.0, 0
    keys = scene.h.tiles.loaded_keys
    for s, q in zip(scene.sensors, scene.queries):
        assert s.ranging == "raycast"
        lo, hi = s.beams.min_range, s.beams.max_range
        for _ in range(poses):
            x = random_state(rng, n, e, depth_lo, depth_hi, spread)
            cast = s.beam_ranges(q, x)
            ren = s.rendered_ranges(q, x)
            one = np.isfinite(cast) ^ np.isfinite(ren)
            if one.any():
                r = np.where(np.isfinite(cast), cast, ren)[one]
                assert np.all(np.minimum(np.abs(r - lo), np.abs(r - hi)) < 1e-3), (x, cast, ren)
            R = rotation_ned_body(*x[3:6])
            o = s.origin_ned(x, R)
            for k in np.flatnonzero(np.isfinite(cast) & np.isfinite(ren)):
                dv = R @ s.beams.dirs_b[k]
                g = grazing_angle(scene.h.grid, keys, o, dv, cast[k])
                diff = abs(cast[k] - ren[k])
                if g > math.radians(5):
                    worst = max(worst, diff)
                worst_normal = max(worst_normal, diff * math.sin(g))
                count += 1
    return worst, worst_normal, count


def volcano(res=5.0, half=1200.0, seed=3):
    """A steep cone (~35 deg flanks, summit 120 m, foot 400 m) with 2 m of random relief on
    every node: a rough, Kolumbo-like seafloor (no such DEM ships with the tests)."""
    n = np.arange(-half, half + res / 2, res)
    N, E = np.meshgrid(n, n, indexing="ij")
    r = np.hypot(N - 300.0, E - 200.0)
    depth = np.clip(120.0 + 0.7 * r, 120.0, 400.0)
    depth += np.random.default_rng(seed).uniform(-1.0, 1.0, depth.shape)
    return LocalDem(-half, -half, res, depth)


def test_woods_hole_raycast_equals_render(tmp_path):
    cfg = DemConfig(cache_dir=tmp_path)
    dem = load_dem(cfg, FRAME)
    n, e = 1500.0, -1200.0                       # Buzzards Bay, 15-25 m of water
    scene = Scene(cfg, [n, e, 3.0] + [0.0] * 9, dem)
    worst, across, count = compare_to_render(scene, np.random.default_rng(1), n, e, 0.0, 10.0)
    assert count > 600
    assert worst < 0.01 and across < 0.001
    print(f"Woods Hole: {count} returns, max |raycast - render| = {worst * 1e3:.3f} mm "
          f"(> 5 deg grazing), {across * 1e3:.3f} mm across the beam")


def test_rough_volcano_across_chunk_and_tile_boundaries(tmp_path):
    """Around (0, 0) four render chunks and four 600 m tiles meet: beams cross their
    boundaries, where neighbouring chunk meshes share boundary cells."""
    cfg = DemConfig(cache_dir=tmp_path, tile_m=600.0, overlap_m=20.0, chunk_m=150.0)
    dem = volcano()
    scene = Scene(cfg, [0.0] * 12, dem)
    assert len(scene.h.tiles.loaded_keys) > 4
    d0 = float(dem.depth_at(0.0, 0.0))
    worst, across, count = compare_to_render(scene, np.random.default_rng(2), 0.0, 0.0,
                                             d0 - 80.0, d0 - 5.0, spread=25.0)
    assert count > 600
    # Where a beam grazes a steep face the render's own error across the beam (float32: a few
    # mm there) is stretched along it by 1/sin(grazing angle): measured 10 cm at 3 deg.
    assert worst < 0.01 and across < 0.01
    print(f"volcano: {count} returns, max |raycast - render| = {worst * 1e3:.3f} mm "
          f"(> 5 deg grazing), {across * 1e3:.3f} mm across the beam")


def test_flat_bottom_raycast_equals_render_and_plane(tmp_path):
    cfg = DemConfig(cache_dir=tmp_path, flat_depth_m=40.0)
    scene = Scene(cfg, [0.0] * 12)
    rng = np.random.default_rng(5)
    worst, across, count = compare_to_render(scene, rng, 0.0, 0.0, 0.0, 35.0)
    assert count > 400 and worst < 0.01 and across < 0.001
    # And the plane z = -40 exactly: range = (40 - origin depth) / beam's down component.
    from augdrake.systems.bathymetry import rotation_ned_body
    for s, q in zip(scene.sensors, scene.queries):
        for _ in range(50):
            x = random_state(rng, 0.0, 0.0, 0.0, 35.0)
            B = (rotation_ned_body(*x[3:6]) @ s.beams.dirs_b.T).T
            with np.errstate(divide="ignore"):
                plane = np.where(B[:, 2] > 0, (40.0 - x[2]) / B[:, 2], np.nan)
            plane[(plane < s.beams.min_range) | (plane > s.beams.max_range)] = np.nan
            assert s.beam_ranges(q, x) == pytest.approx(plane, abs=1e-9, nan_ok=True)


def test_unknown_bottom_edges_agree_with_render(tmp_path):
    D = np.full((241, 241), 30.0) + np.random.default_rng(0).uniform(0, 3, (241, 241))
    D[100:141, 100:141] = np.nan                 # 200 m unknown-bottom patch at the centre
    D[60:63, 170:175] = np.nan                   # and a small one
    dem = LocalDem(-600.0, -600.0, 5.0, D)
    scene = Scene(DemConfig(cache_dir=tmp_path, tile_m=600.0, overlap_m=20.0), [-100.0] + [0.0]
                  * 11, dem)
    worst, across, count = compare_to_render(scene, np.random.default_rng(7), -100.0, 0.0,
                                             0.0, 20.0, spread=15.0)
    assert count > 300 and worst < 0.01 and across < 0.001


def test_missing_chunk_raises_for_the_raycast_dvl(tmp_path):
    """A chunk under the footprint that is not registered raises, never "no bottom": also
    after a ping cached the footprint's packed meshes."""
    x = np.zeros(12)
    x[0:3] = [10.0, 10.0, 20.0]
    scene = Scene(DemConfig(cache_dir=tmp_path, tile_m=600.0, overlap_m=20.0), x,
                  volcano())
    dvl, q = scene.sensors[1], scene.queries[1]
    x[2] = float(scene.h.dem.depth_at(10.0, 10.0)) - 30.0
    assert np.isfinite(dvl.beam_ranges(q, x)).all()
    tiles = scene.h.tiles
    key = scene.h.grid.chunk_keys_in_disc(x[0], x[1], 1.0)[0]
    sg = tiles.scene_graph
    sgc = sg.GetMyMutableContextFromRoot(scene.sim.get_mutable_context())
    sg.RemoveGeometry(sgc, tiles.source_id, tiles._gids.pop(key))
    q = scene.query()
    with pytest.raises(RuntimeError, match="not loaded"):
        dvl.beam_ranges(q, x)


def test_surfaces_live_while_their_chunks_are_registered(tmp_path):
    """TileGrid holds a chunk's triangles from its registration to its removal."""
    dem = volcano(res=10.0, half=3000.0)
    fn = straight_track([0.0, -2500.0, 100.0], math.radians(90), 40.0)   # 4.8 km east
    b = DiagramBuilder()
    sg = b.AddSystem(SceneGraph())
    h = add_bathymetry(b, sg, DemConfig(cache_dir=tmp_path, tile_m=600.0, overlap_m=20.0,
                                        chunk_m=150.0), FRAME, dem=dem,
                       max_sensor_range_m=100.0)
    src = b.AddSystem(ReplayedState(fn))
    b.Connect(src.get_output_port(), h.tiles.get_input_port(0))
    b.Connect(src.get_output_port(), h.poses["glider"].get_input_port())
    sim = Simulator(b.Build())
    h.tiles.install(sim)
    for t in np.arange(10.0, 121.0, 10.0):
        sim.AdvanceTo(t)
        assert set(h.grid._csurf) == set(h.tiles.loaded_keys)
    assert h.manager.unloads > 20


def test_mesh_surface_is_the_registered_obj_mesh(tmp_path):
    """The ray cast's triangles are the OBJ file's, vertex for vertex; and the OBJ text is the
    one written before the surfaces existed (cached mesh files stay valid)."""
    D = volcano(res=3.3, half=200.0).depth.copy()
    D[10:14, 20:30] = np.nan
    dem = LocalDem(-201.37, 77.123456, 3.3, D)
    grid = TileGrid(dem, 300.0, 10.0, tmp_path, chunk_m=150.0)
    ck = grid.chunk_keys_in_disc(0.0, 150.0, 10.0)
    assert ck
    for k in ck:
        text = grid.chunk_mesh_path(k).read_text()
        v = np.array([[float(a) for a in ln.split()[1:]] for ln in text.splitlines()
                      if ln.startswith("v ")])
        f = np.array([[int(a.split("//")[0]) - 1 for a in ln.split()[1:]]
                      for ln in text.splitlines() if ln.startswith("f ")])
        s = grid.chunk_surface(k)
        obj_tris = np.sort(v[f].reshape(len(f), 9), axis=0)
        H, W = s.z.shape
        tris = []
        for i in range(H - 1):
            for j in range(W - 1):
                z = s.z[i:i + 2, j:j + 2]
                if np.isfinite(z).all():
                    a = (s.x[j], s.y[i], z[0, 0])
                    b = (s.x[j + 1], s.y[i], z[0, 1])
                    c = (s.x[j], s.y[i + 1], z[1, 0])
                    d = (s.x[j + 1], s.y[i + 1], z[1, 1])
                    tris += [a + b + d, a + d + c]
        assert np.array_equal(np.sort(np.array(tris), axis=0), obj_tris)
        # The text as written before: "v {x:.3f} {y:.3f} {z:.3f}" of mesh_arrays' vertices.
        verts = mesh_arrays(grid._chunk_sub(k))[0]
        assert re.findall(r"^v .*$", text, re.M) == [f"v {x:.3f} {y:.3f} {z:.3f}"
                                                      for x, y, z in verts]
    assert mesh_surface(LocalDem(0.0, 0.0, 1.0, np.full((3, 3), np.nan))) is None


def packed_volcano():
    dem = volcano(res=7.0, half=300.0)
    grid = TileGrid(dem, 300.0, 10.0, None, chunk_m=100.0)
    keys = grid.chunk_keys_in_disc(0.0, 0.0, 150.0)
    return raycast.pack_surfaces(grid.chunk_surface(k) for k in keys)


@pytest.mark.skipif(not compiled.enabled(), reason="numba unavailable/disabled")
def test_compiled_kernel_equals_python():
    hdr, data = packed_volcano()
    fast, slow = raycast.kernels(True)["cast_beams"], raycast.kernels(False)["cast_beams"]
    assert fast is not slow
    rng = np.random.default_rng(11)
    dirs = rng.normal(size=(64, 3))
    dirs[:, 2] = np.abs(dirs[:, 2])
    dirs[:8, :2] = 0.0                            # vertical and axis-aligned beams too
    dirs[8:16, 0] = 0.0
    dirs[16:24, 1] = 0.0
    dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
    n_hits = 0
    for _ in range(40):
        x = random_state(rng, 0.0, 0.0, 100.0, 250.0, spread=120.0)
        p = rng.uniform(-1, 1, 3)
        a, b = np.empty(64), np.empty(64)
        fast(x, dirs, p, 1.0, 300.0, hdr, data, a)
        slow(x, dirs, p, 1.0, 300.0, hdr, data, b)
        assert np.array_equal(np.isnan(a), np.isnan(b))
        # measured: bit-identical (numba keeps IEEE order, no fastmath); 1e-12 allows a libm ulp
        assert np.max(np.abs(a - b), initial=0.0, where=np.isfinite(a)) <= 1e-12
        n_hits += int(np.isfinite(a).sum())
    assert n_hits > 1000


def test_vertices_edges_and_sloped_plane_exactly():
    """On a tilted plane (every triangle lies in it) the ray cast is the plane intersection for
    beams aimed at nodes, along grid lines and across cell diagonals: no gaps at shared edges."""
    res = 4.0
    n = np.arange(0.0, 200.0 + res / 2, res)
    N, E = np.meshgrid(n, n, indexing="ij")
    dem = LocalDem(0.0, 0.0, res, 50.0 + 0.125 * N - 0.25 * E)   # exact in binary and in mm
    hdr, data = raycast.pack_surfaces([mesh_surface(dem)])
    cast = raycast.kernels()["cast_ray"]
    n_hits = 0
    for a, b in ((10, 20), (25, 25), (40, 13), (3, 47)):
        o = np.array([n[a], n[b], 45.0 + 0.125 * n[a] - 0.25 * n[b]])   # 5 m above node (a, b)
        for (dn, de, dd) in ((0.0, 0.0, 1.0), (0.0, 1.0, 1.0), (1.0, 0.0, 1.0), (1.0, 1.0, 1.0),
                             (-1.0, 1.0, 1.0), (1.0, -2.0, 3.0), (0.0, 1.0, 0.5)):
            d = np.array([dn, de, dd]) / math.sqrt(dn * dn + de * de + dd * dd)
            # NED plane depth = 50 + 0.125 n - 0.25 e; the meshes are ENU: (e, n, -depth)
            t = (50.0 + 0.125 * o[0] - 0.25 * o[1] - o[2]) / (d[2] - 0.125 * d[0] + 0.25 * d[1])
            hit = o + t * d
            if not (0.0 <= hit[0] <= 200.0 and 0.0 <= hit[1] <= 200.0):
                t = math.nan                      # past the mesh's edge: no return
            got = cast(o[1], o[0], -o[2], d[1], d[0], -d[2], 400.0, hdr, data)
            assert got == pytest.approx(t, abs=1e-9, nan_ok=True), (o, d)
            n_hits += math.isfinite(got)
    assert n_hits >= 20


def test_noisy_pings_raycast_and_render_agree_through_the_systems(tmp_path):
    """The same seeded altimeter and DVL, ray-cast and rendered (``ranging="render"``), flown
    over Buzzards Bay: equal noise, validity, dropouts and modes; readings within 1 cm."""
    cfg = DemConfig(cache_dir=tmp_path)
    dem = load_dem(cfg, FRAME)
    fn = straight_track([1200.0, -1300.0, 3.0], math.radians(315), 2.0, math.radians(-20))
    b = DiagramBuilder()
    sg = b.AddSystem(SceneGraph())
    h = add_bathymetry(b, sg, cfg, FRAME, dem=dem, max_sensor_range_m=100.0)
    src = b.AddSystem(ReplayedState(fn))
    b.Connect(src.get_output_port(), h.tiles.get_input_port(0))
    b.Connect(src.get_output_port(), h.poses["glider"].get_input_port())
    cast, ren = (add_sensor_suite(
        b, src.get_output_port(), h.grid, query=sg.get_query_output_port(), ranging=ranging,
        name=ranging, altimeter=AltimeterConfig(period_s=2.0, seed=3, dropout=0.1),
        dvl=DvlConfig(period_s=2.0, seed=4, sigma_range_m=0.02))
        for ranging in ("raycast", "render"))
    sim = Simulator(b.Build())
    h.tiles.install(sim)
    names = ("altitude_m", "altitude_valid", "dvl_ranges_m", "dvl_velocity_body", "dvl_valid",
             "dvl_mode", "dvl_altitude_m")
    worst, valid = 0.0, 0
    for k in range(60):
        sim.AdvanceTo(2.0 * k + 0.1)
        root = sim.get_context()
        for name in names:
            a = read(cast, root, name)
            r = read(ren, root, name)
            assert np.array_equal(np.isnan(a), np.isnan(r)), (k, name, a, r)
            ok = np.isfinite(a)
            if name.endswith(("valid", "mode")):
                assert np.array_equal(a, r)
                valid += int(a[0])
            elif name != "dvl_velocity_body":  # the bottom-track solve uses no ranges
                worst = max(worst, float(np.max(np.abs(a[ok] - r[ok]), initial=0.0)))
            else:
                assert np.array_equal(a, r)
    assert cast.altimeter.dropped == ren.altimeter.dropped >= 1
    assert valid > 150 and worst < 0.01
