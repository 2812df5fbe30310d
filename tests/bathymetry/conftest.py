import sys
from pathlib import Path

import pytest
from pydrake.geometry import SceneGraph
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder

from augdrake.systems.bathymetry import ReplayedState, add_bathymetry
from augdrake.systems.range_sensors import AltimeterConfig, DvlConfig

sys.path.insert(0, str(Path(__file__).parent))
from sensor_rig import add_sensor_suite  # noqa: E402


@pytest.fixture
def altimeter_dvl_on_replay():
    """A function building a noise-free altimeter + DVL over ``dem_cfg`` (or ``dem``) carried
    by a scripted vehicle ``fn(t) -> state``; returns (simulator, bathymetry handles, the
    NavigationSuite holding both) with the tile manager installed."""
    def build(dem_cfg, frame, fn, *, period_s, max_sensor_range_m, dem=None):
        b = DiagramBuilder()
        sg = b.AddSystem(SceneGraph())
        h = add_bathymetry(b, sg, dem_cfg, frame, dem=dem,
                           max_sensor_range_m=max_sensor_range_m)
        src = b.AddSystem(ReplayedState(fn))
        b.Connect(src.get_output_port(), h.tiles.get_input_port(0))
        b.Connect(src.get_output_port(), h.poses["glider"].get_input_port())
        suite = add_sensor_suite(
            b, src.get_output_port(), h.grid, query=sg.get_query_output_port(), frame=frame,
            altimeter=AltimeterConfig(period_s=period_s, sigma_m=0, sigma_fraction=0,
                                      dropout=0),
            dvl=DvlConfig(period_s=period_s, sigma_mps=0))
        sim = Simulator(b.Build())
        h.tiles.install(sim)
        return sim, h, suite
    return build
