"""The single NED -> Drake world (ENU) converter, vehicle poses in SceneGraph, config loading."""

import math

import numpy as np
import pytest
from pydrake.geometry import SceneGraph
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource

from augdrake import config
from augdrake.environment.dem import DemConfig
from augdrake.errors import InputError
from augdrake.systems.bathymetry import (R_WN, VehiclePose, ned_point_to_world, ned_to_world,
                                         world_point_to_ned)


def test_ned_to_enu_world():
    x = np.zeros(12)
    x[0:3] = [100.0, 20.0, 7.0]          # 100 m north, 20 m east, 7 m deep
    X = ned_to_world(x)
    assert X.translation() == pytest.approx([20.0, 100.0, -7.0])
    # Heading east: body forward (FRD x) is world +x (east); body down is world -z.
    x[5] = math.radians(90)
    R = ned_to_world(x).rotation().matrix()
    assert R @ [1, 0, 0] == pytest.approx([1, 0, 0], abs=1e-12)
    assert R @ [0, 0, 1] == pytest.approx([0, 0, -1], abs=1e-12)
    assert R @ [0, 1, 0] == pytest.approx([0, -1, 0], abs=1e-12)   # starboard = south
    # Nose up 30 deg heading north: forward points north and up.
    x[5], x[4] = 0.0, math.radians(30)
    fwd = ned_to_world(x).rotation().matrix() @ [1, 0, 0]
    assert fwd == pytest.approx([0, math.cos(math.radians(30)), math.sin(math.radians(30))])
    # Points round-trip, and R_WN is a proper rotation (det +1 with the body FRD handedness).
    p = np.array([[1.0, 2.0, 3.0], [-4.0, 5.0, -6.0]])
    assert world_point_to_ned(ned_point_to_world(p)) == pytest.approx(p)
    assert np.linalg.det(ned_to_world(x).rotation().matrix()) == pytest.approx(1.0)


def test_vehicle_pose_reaches_scenegraph():
    b = DiagramBuilder()
    sg = b.AddSystem(SceneGraph())
    vp = b.AddSystem(VehiclePose(sg, "g1"))
    b.Connect(vp.get_output_port(), sg.get_source_pose_port(vp.source_id))
    x = np.zeros(12)
    x[0:6] = [5.0, -3.0, 12.0, 0.1, -0.2, 2.0]
    src = b.AddSystem(ConstantVectorSource(x))
    b.Connect(src.get_output_port(), vp.get_input_port())
    d = b.Build()
    ctx = d.CreateDefaultContext()
    q = sg.get_query_output_port().Eval(sg.GetMyContextFromRoot(ctx))
    X = q.GetPoseInWorld(vp.frame_id)
    assert np.allclose(X.GetAsMatrix4(), ned_to_world(x).GetAsMatrix4(), atol=1e-12)
    assert X.translation() == pytest.approx([-3.0, 5.0, -12.0])


def test_bathymetry_config_is_strict(tmp_path):
    p = tmp_path / "s.yaml"
    p.write_text("bathymetry:\n  tile_m: 1000\n  overlap_m: 40\n  keep_tiles: 9\n")
    cfg = config.load(DemConfig, p, section="bathymetry")
    assert cfg.tile_m == 1000.0 and cfg.keep_tiles == 9 and cfg.file is None
    p.write_text("bathymetry:\n  tile_m: 1000\n  tiles_m: 3\n")
    with pytest.raises(InputError) as e:
        config.load(DemConfig, p, section="bathymetry")
    assert e.value.line == 3 and "tiles_m" in e.value.field
    p.write_text("bathymetry:\n  tile_m: 100\n  overlap_m: 60\n")
    with pytest.raises(InputError, match="overlap_m"):
        config.load(DemConfig, p, section="bathymetry")


def test_optional_camera_sees_the_seafloor(tmp_path):
    from augdrake.environment.dem import LocalDem
    from augdrake.geo import LocalFrame
    from augdrake.systems.bathymetry import add_bathymetry
    from augdrake.systems.range_sensors import SeafloorCameraConfig, add_seafloor_camera
    n = np.arange(0, 601, 5.0)
    dem = LocalDem(-300.0, -300.0, 5.0, np.full((len(n), len(n)), 30.0))
    b = DiagramBuilder()
    sg = b.AddSystem(SceneGraph())
    h = add_bathymetry(b, sg, DemConfig(tile_m=300.0, overlap_m=10.0, cache_dir=tmp_path),
                       LocalFrame(41.5, -70.7), dem=dem, max_sensor_range_m=60.0)
    x = np.zeros(12)
    x[2] = 10.0                                        # 20 m above a flat 30 m bottom
    src = b.AddSystem(ConstantVectorSource(x))
    b.Connect(src.get_output_port(), h.tiles.get_input_port(0))
    b.Connect(src.get_output_port(), h.poses["glider"].get_input_port())
    cam = add_seafloor_camera(b, sg, h.poses["glider"], SeafloorCameraConfig(
        width=64, height=48, tilt_forward_deg=0.0, period_s=5.0))
    sim = Simulator(b.Build())
    h.tiles.install(sim)
    sim.AdvanceTo(1.0)
    c = cam.GetMyContextFromRoot(sim.get_context())
    depth = cam.depth_image_32F_output_port().Eval(c).data[:, :, 0]
    assert depth[24, 32] == pytest.approx(20.0, abs=0.05)      # straight down
    assert np.all(np.isfinite(depth)) and depth.max() < 30.0    # the floor fills the view
    rgb = cam.color_image_output_port().Eval(c).data
    centre = rgb[24, 32, :3].astype(int)
    # Seafloor diffuse colour is brown (R > G > B); Drake's default background is sky blue.
    assert centre[0] > centre[2] + 20, centre


def test_add_bathymetry_rejects_a_mission_off_the_dem():
    from augdrake.environment.dem import DEFAULT_ORIGIN
    from augdrake.geo import LocalFrame
    from augdrake.systems.bathymetry import add_bathymetry
    frame = LocalFrame(*DEFAULT_ORIGIN)
    b = DiagramBuilder()
    sg = b.AddSystem(SceneGraph())
    with pytest.raises(InputError, match="does not cover mission point n=12000"):
        add_bathymetry(b, sg, DemConfig(), frame, mission_points_ne=[(0.0, 0.0), (12000.0, 0.0)])
    h = add_bathymetry(b, sg, DemConfig(), frame, mission_points_ne=[(0.0, 0.0)])
    assert h.dem.covers(0.0, 0.0, 100.0)
