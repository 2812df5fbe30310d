"""SlocumController LeafSystem: ports, state in the Context, closed loop in a Drake diagram."""

import math
import sys
from pathlib import Path

import numpy as np
import pytest
from pydrake.common.value import AbstractValue
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder, EventStatus, LeafSystem
from pydrake.systems.primitives import ConstantVectorSource

sys.path.insert(0, str(Path(__file__).parent))
from glider_plant import CrudePlant, turning_points  # noqa: E402

from augdrake.io.dba import read_dba  # noqa: E402
from augdrake.slocum import engine as E  # noqa: E402
from augdrake.slocum.mission import load_mission  # noqa: E402
from augdrake.layouts import ACTUATOR_COMMANDS_SIZE  # noqa: E402
from augdrake.status import STATUS_INDEX, STATUS_SIZE  # noqa: E402
from augdrake.systems.slocum_controller import SlocumController  # noqa: E402

REPO = Path(__file__).resolve().parents[2]
WH = REPO / "missions" / "woods_hole" / "missions"
LAT0, LON0 = 41.52, -70.68


class CrudePlantSystem(LeafSystem):
    """The test's crude kinematic glider as a discrete (1 s) Drake system producing the
    glider_status vector from the four SI actuator commands."""

    def __init__(self, plant: CrudePlant, pump_name: str):
        super().__init__()
        self._pump = pump_name
        self._in = {n: self.DeclareVectorInputPort(n, 1) for n in (
            "battery_position_cmd_m", "ballast_volume_cmd_m3", "fin_angle_cmd_rad",
            "thruster_cmd")}
        self._plant = self.DeclareAbstractState(AbstractValue.Make(plant))
        self.DeclareVectorOutputPort("glider_status", STATUS_SIZE, self._status,
                                     prerequisites_of_calc={self.all_state_ticket()})
        self.DeclarePeriodicUnrestrictedUpdateEvent(1.0, 0.0, self._advance)

    def _advance(self, context, state):
        p = state.get_mutable_abstract_state(self._plant).get_mutable_value()
        cmds = {"c_battpos": self._in["battery_position_cmd_m"].Eval(context)[0] / 0.0254,
                self._pump: -self._in["ballast_volume_cmd_m3"].Eval(context)[0] * 1e6,
                "c_fin": self._in["fin_angle_cmd_rad"].Eval(context)[0]}
        p.advance(cmds, self._pump, 1.0)
        return EventStatus.Succeeded()

    def _status(self, context, out):
        p = context.get_abstract_state(self._plant).get_value()
        g = np.full(STATUS_SIZE, np.nan)
        lat, lon = p.latlon()
        gps = p.depth < 0.3
        vals = dict(depth_m=p.depth, pressure_pa=p.depth * 1e4, roll_rad=0.0,
                    pitch_rad=p.pitch, heading_rad=p.heading,
                    magnetic_heading_rad=(p.heading + p.magvar) % (2 * math.pi),
                    yaw_rate_rad_s=0.0, depth_rate_m_s=p.w, speed_m_s=p.U, dr_lat_deg=lat,
                    dr_lon_deg=lon, gps_valid=1.0 if gps else 0.0,
                    altitude_m=p.water_depth - p.depth, altitude_valid=1.0,
                    water_vx_m_s=0.0, water_vy_m_s=0.0, fin_angle_rad=p.fin,
                    battery_position_m=p.bat * 0.0254, ballast_volume_m3=-p.pump * 1e-6,
                    thruster_power_w=0.0, true_lat_deg=lat, true_lon_deg=lon)
        if gps:
            vals |= dict(gps_lat_deg=lat, gps_lon_deg=lon)
        for k, v in vals.items():
            g[STATUS_INDEX[k]] = v
        out.SetFromVector(g)


def closed_loop(mission_file, log_dir=None):
    m = load_mission(mission_file)
    b = DiagramBuilder()
    ctrl = b.AddNamedSystem("glider/slocum_controller", SlocumController(m, log_dir=log_dir))
    pump = "c_de_oil_vol" if m.deep_pump else "c_ballast_pumped"
    plant = b.AddNamedSystem("glider/plant", CrudePlantSystem(
        CrudePlant(LAT0, LON0, magvar=m.sensor("m_gps_mag_var")), pump))
    for n in ("battery_position_cmd_m", "ballast_volume_cmd_m3", "fin_angle_cmd_rad",
              "thruster_cmd"):
        b.Connect(ctrl.GetOutputPort(n), plant.GetInputPort(n))
    b.Connect(plant.GetOutputPort("glider_status"), ctrl.GetInputPort("glider_status"))
    return b.Build(), ctrl


def test_ports_and_no_direct_feedthrough():
    m = load_mission(WH / "wh_yo.mi")
    c = SlocumController(m)
    assert c.get_input_port(0).get_name() == "glider_status"
    assert c.get_input_port(0).size() == STATUS_SIZE
    names = [c.get_output_port(i).get_name() for i in range(c.num_output_ports())]
    assert names == ["actuator_commands", "battery_position_cmd_m", "ballast_volume_cmd_m3",
                     "fin_angle_cmd_rad", "thruster_cmd", "mission_status",
                     "altimeter_ping_interval_s"]
    assert c.GetOutputPort("actuator_commands").size() == ACTUATOR_COMMANDS_SIZE
    assert not c.HasAnyDirectFeedthrough()
    assert c.cycle_time == 4.0


def test_state_lives_in_the_context_and_clones_independently():
    m = load_mission(WH / "wh_yo.mi")
    b = DiagramBuilder()
    ctrl = b.AddSystem(SlocumController(m))
    g = np.zeros(STATUS_SIZE)
    g[STATUS_INDEX["dr_lat_deg"]], g[STATUS_INDEX["dr_lon_deg"]] = LAT0, LON0
    g[STATUS_INDEX["gps_lat_deg"]], g[STATUS_INDEX["gps_lon_deg"]] = LAT0, LON0
    g[STATUS_INDEX["gps_valid"]] = 1.0
    src = b.AddSystem(ConstantVectorSource(g))
    b.Connect(src.get_output_port(), ctrl.get_input_port(0))
    d = b.Build()
    sim = Simulator(d)
    ctx = sim.get_mutable_context()
    cctx = ctrl.GetMyContextFromRoot(ctx)
    other = d.CreateDefaultContext()
    sim.AdvanceTo(40.0)
    eng = ctrl.engine(cctx)
    # cycles at t = 0, 4, ..., 36: the event at t = 40 opens the next step
    assert eng.s["m_cycle_number"] == 10
    assert ctrl.engine(ctrl.GetMyContextFromRoot(other)).s["m_cycle_number"] == 0
    # the yo started after prepare_to_dive got its fix: the outputs carry the dive commands
    bat = ctrl.GetOutputPort("battery_position_cmd_m").Eval(cctx)[0]
    vb = ctrl.GetOutputPort("ballast_volume_cmd_m3").Eval(cctx)[0]
    assert eng.behaviors[6].state == E.ACTIVE
    # the status is frozen (battery never arrives), so the climb->dive sequence is still on
    # its first move: the pump keeps the surface value until the battery stage times out
    assert eng.s["x_inflecting"] == 1 and eng.s["dc_c_ballast_pumped"] == -226.0
    assert vb == pytest.approx(-eng.s["c_ballast_pumped"] * 1e-6)
    assert bat == pytest.approx(eng.s["c_battpos"] * 0.0254)
    assert ctrl.GetOutputPort("fin_angle_cmd_rad").Eval(cctx)[0] == eng.s["c_fin"]
    assert ctrl.GetOutputPort("thruster_cmd").Eval(cctx)[0] == E.actuator_commands(eng)[3]
    assert ctrl.GetOutputPort("mission_status").Eval(cctx).tolist() == [0.0, 1.0]
    clone = ctx.Clone()
    sim.AdvanceTo(80.0)
    assert ctrl.engine(ctrl.GetMyContextFromRoot(clone)).s["m_cycle_number"] == 10
    assert ctrl.engine(cctx).s["m_cycle_number"] == 20


def test_box_mission_flies_in_a_drake_diagram(tmp_path):
    d, ctrl = closed_loop(WH / "wh_box.mi", log_dir=tmp_path)
    sim = Simulator(d)
    ctx = sim.get_mutable_context()
    cctx = ctrl.GetMyContextFromRoot(ctx)
    t = 0.0
    while t < 20000.0:
        t += 600.0
        sim.AdvanceTo(t)
        if not ctrl.engine(cctx).running:
            break
    ctrl.close_log()
    eng = ctrl.engine(cctx)
    assert eng.result == E.MS_COMPLETED_NORMALLY
    assert ctrl.GetOutputPort("mission_status").Eval(cctx).tolist() == [-1.0, 0.0]
    log = (tmp_path / "wh_box.log").read_text()
    assert [f"reached waypoint {i}" in log for i in range(4)] == [True] * 4
    tags, names, units, data = read_dba(tmp_path / "wh_box.dba")
    depth = data[:, names.index("m_depth")]
    assert depth.max() > 14.5 and names[0] == "m_present_time"
    assert np.all(np.diff(data[:, 0]) == 4.0)


def field_diagram(model, mission_file, log_dir=None):
    """Field vehicle (dynamic or kinematic plant), actuators, navigation stack and the
    SlocumController, with the project's simulator defaults."""
    import dataclasses
    from augdrake.diagrams.glider import add_glider
    from augdrake.diagrams.slocum import add_slocum_controller
    from augdrake.geo import LocalFrame
    from augdrake.simconfig import make_simulator
    from augdrake.systems.navigation import NavigationConfig, add_navigation
    from augdrake.vehicles.params import load_vehicle
    p = dataclasses.replace(load_vehicle("field"), model=model)
    b = DiagramBuilder()
    g = add_glider(b, p, "glider")
    nav = add_navigation(b, NavigationConfig().with_seed(3), LocalFrame(LAT0, LON0),
                         state=g.state, battery_position=g.battery_position_m,
                         ballast_volume=g.ballast_volume_m3, fin_angle=g.fin_angle_rad,
                         thruster_power=g.electrical_power_w,
                         speed_through_water=g.speed_through_water_m_s, name="glider")
    ctrl = add_slocum_controller(b, g, nav.glider_status, load_mission(mission_file),
                                 log_dir=log_dir)
    sim = make_simulator(b.Build())
    ctx = sim.get_mutable_context()
    g.set_initial_state(ctx, np.zeros(12))
    return sim, ctx, ctrl


@pytest.mark.parametrize("model", ["dynamic", "kinematic"])
def test_stock_mission_on_the_field_vehicle_with_navigation(model):
    """The real plant (6-DOF or kinematic flight model), actuators and navigation stack under
    the SlocumController: yos between the target depths at the commanded pitch, steering to
    the first waypoint, no abort."""
    sim, ctx, ctrl = field_diagram(model, WH / "wh_yo.mi")
    cctx = ctrl.GetMyContextFromRoot(ctx)
    rows = []
    t = 0.0
    while t < 1200.0:
        t += 4.0
        sim.AdvanceTo(t)
        s = ctrl.engine(cctx).s
        rows.append((s["m_depth"], s["m_pitch"], s["cc_final_depth_state_mode"],
                     s["x_inflecting"], s["m_dist_to_wpt"], s["c_pitch"]))
    eng = ctrl.engine(cctx)
    assert eng.status == "running" and eng.abort_code is None
    r = np.array(rows)
    assert eng.s["m_tot_num_inflections"] >= 6
    tp = turning_points(r[:, 0])
    bottoms = [x for k, _, x in tp if k == "bottom" and x > 5]
    tops = [x for k, i, x in tp if k == "top" and 0.5 < x < 10]
    assert bottoms and all(15.0 <= x <= 18.5 for x in bottoms)
    assert tops and all(0.5 <= x <= 3.0 for x in tops)
    diving = (r[:, 2] == E.DS_DIVING) & (r[:, 3] == 0) & (r[:, 0] > 6) & (r[:, 0] < 14)
    assert np.degrees(abs(np.median(r[diving, 1]) - (-0.4538))) < 3.0
    dist = r[:, 4]
    assert dist[-1] < dist[dist > 0][0] - 150.0                 # closing on waypoint A


@pytest.mark.slow
@pytest.mark.parametrize("model, name", [("dynamic", "wh_yo"), ("kinematic", "wh_box")])
def test_mission_end_to_end_on_the_field_vehicle(model, name, tmp_path):
    """Issue 5 'done when': the mission flies end to end; events asserted from the log."""
    from augdrake.geo import distance_m
    from augdrake.slocum.mission import ddmm_to_deg
    sim, ctx, ctrl = field_diagram(model, WH / f"{name}.mi", log_dir=tmp_path)
    cctx = ctrl.GetMyContextFromRoot(ctx)
    t = 0.0
    while t < 12 * 3600.0 and ctrl.engine(cctx).running:
        t += 1800.0
        sim.AdvanceTo(t)
    ctrl.close_log()
    eng = ctrl.engine(cctx)
    assert eng.result == E.MS_COMPLETED_NORMALLY
    log = (tmp_path / f"{name}.log").read_text().splitlines()
    tags, names, units, data = read_dba(tmp_path / f"{name}.dba")
    col = {n: data[:, i] for i, n in enumerate(names)}
    tt = col["m_present_time"] - col["m_present_time"][0]
    spec = next(b for b in eng.mission.behaviors if b.name == "goto_list")
    n_wpt = len(spec.waypoints) if name == "wh_yo" else 4
    hits = [ln for ln in log if "reached waypoint" in ln]
    assert [h.split("reached waypoint ")[1].split()[0] for h in hits] == \
        [str(i) for i in range(n_wpt)]
    radius = spec.value("list_when_wpt_dist")
    for h in hits:
        th = float(h.split()[1])
        k = int(np.searchsorted(tt, th))
        # by its own navigation (the logged row already points at the next waypoint)
        assert float(h.split("(dist ")[1].split(" m")[0]) <= radius + 0.05   # .1f rounding
        if spec.waypoints[0].units == 2:
            i = int(h.split("reached waypoint ")[1].split()[0])
            w = spec.waypoints[i]
            true = distance_m(ddmm_to_deg(col["xs_true_lat"][k]),
                              ddmm_to_deg(col["xs_true_lon"][k]), w.lat_deg, w.lon_deg)
            assert true < radius + 100.0                         # DR error between fixes
    # every surfacing reaches the top and gets a GPS fix
    active = col["x_surface_active"] > 0
    edges = np.flatnonzero(np.diff(active.astype(int)))
    spans = list(zip(edges[::2] + 1, edges[1::2] + 1))
    assert len(spans) >= (n_wpt if name == "wh_yo" else 1)   # the box surfaces at the end
    for a, b in spans:
        assert col["m_depth"][a:b].min() < 1.0 and (col["m_gps_status"][a:b] == 0).any()
    # yo turns at the target depths (15 m down, 3 m up), from the behavior log
    dive = [float(ln.split(" at ")[1].split(" m")[0]) for ln in log if "dive half" in ln]
    climb = [float(ln.split(" at ")[1].split(" m")[0]) for ln in log if "climb half" in ln]
    assert len(dive) >= 10 and min(dive) >= 15.0 and max(dive) < 16.0
    assert max(climb) <= 3.0
    assert col["m_depth"].max() < 19.0
    assert any("STATE Active -> Mission Complete" in ln for ln in log)
