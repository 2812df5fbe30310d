"""The Drake GliderFlightModel and the vectorized replay used by validate are one model: drive
the system with 40 min of comet's measured actuators and compare."""

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import TrajectorySource
from pydrake.trajectories import PiecewisePolynomial

from augdrake.flightseries import prepare, running_mean
from augdrake.io.flightdata import read_flight_csv
from augdrake.physics import flight_model as fm
from augdrake.physics.scalar import FLOAT
from augdrake.diagrams.glider import connect_rigid_inputs
from augdrake.systems.flight_model import GliderFlightModel
from augdrake.flightseries import replay_kinematic
from augdrake.vehicles.params import DATA_DIR, load_vehicle

pytestmark = pytest.mark.slow


def test_system_matches_replay_on_measured_actuators(test_data):
    v = load_vehicle(str(DATA_DIR / "comet.yaml"))
    d = read_flight_csv(test_data / "flight" / "comet-2016-174_ctd.csv")
    s = prepare(d, v.flight_model.pitch_sensor)
    n = np.searchsorted(s.t, s.t[0] + 2400.0)
    t = s.t[:n] - s.t[0]
    b = DiagramBuilder()
    g = b.AddSystem(GliderFlightModel(v, actuators=False))
    measured = {}
    for name, series in [("battery_position_m", s.d_b), ("ballast_volume_m3", -s.dV),
                         ("fin_angle_rad", s.fin), ("water_density_kg_m3", s.rho)]:
        traj = PiecewisePolynomial.FirstOrderHold(t, series[:n].reshape(1, -1))
        measured[name] = b.AddSystem(TrajectorySource(traj)).get_output_port()
    connect_rigid_inputs(b, g, **measured)
    diagram = b.Build()
    sim = Simulator(diagram)
    ctx = sim.get_mutable_context()
    gc = g.GetMyContextFromRoot(ctx)
    k = fm.FlightConstants.from_params(v.flight_model)
    g.set_initial_state(gc, fm.steady_state(FLOAT, k, (0.0, 0.0, s.z[0]), s.theta[0], 0.0,
                                            s.dV[0], s.rho[0]))
    th, wu = np.empty(n), np.empty(n)
    for i, ti in enumerate(t):
        sim.AdvanceTo(ti)
        x = g.GetOutputPort("state").Eval(gc)
        th[i] = x[4]
        wu[i] = -g.GetOutputPort("velocity_ned").Eval(gc)[2]
    sub = prepare(d, v.flight_model.pitch_sensor)
    for f in ("t", "p", "theta", "dV", "d_b", "fin", "rho", "z", "w_obs"):
        setattr(sub, f, getattr(sub, f)[:n])
    rep = replay_kinematic(sub, v)
    deep = sub.z > 3.0
    # The replay integrates the pitch alone; the system's Euler kinematics couple the turn
    # rate into it through the small roll the turn leaves (phi ~ tau_v r tan(theta)). Largest
    # where the turn rate jumps with alpha (K_a, K_l) at an inflection: 0.25 deg at the 39 m
    # bottom of t = 2205 s with comet's fitted law (0.12 before its list term), RMS 0.035.
    dth = np.degrees(np.abs(th - rep["theta"])[deep])
    assert np.max(dth) < 0.3 and np.sqrt(np.mean(dth ** 2)) < 0.05
    # The system takes the pressure from its own depth, the replay the measured one.
    dw = running_mean(wu - rep["w_up"], t, 60.0)[deep]
    assert 100 * np.sqrt(np.mean(dw ** 2)) < 0.15
