"""Steady-glide physics and the GliderFlightModel system (no field data needed except the
gliderflight reference output, which the published model must reproduce)."""

import dataclasses
import math

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder

from augdrake.io.flightdata import read_flight_csv
from augdrake.physics import flight_model as fm
from augdrake.physics.scalar import FLOAT
from augdrake.diagrams.glider import connect_rigid_inputs
from augdrake.systems.flight_model import GliderFlightModel
from augdrake.vehicles.flight_params import FlightModelParams
from augdrake.vehicles.params import load_vehicle


@pytest.mark.parametrize("cd0", [0.12, 0.15, 0.3, 0.6])
def test_alpha_solves_the_polar_equation(cd0):
    k = fm.FlightConstants.from_params(FlightModelParams(cd0=cd0))
    th = np.radians(np.concatenate([np.linspace(-85, -1, 400), np.linspace(1, 85, 400)]))
    al = fm.solve_alpha(fm.NUMPY, k, th)
    res = al - (k.cd0 + k.cd1 * al ** 2) / (k.a * np.tan(th + al))
    assert np.max(np.abs(res)) < 1e-6
    assert np.all(np.sign(al) == np.sign(th))


def test_steady_glide_reproduces_gliderflight_reference_output(test_data):
    """gliderflight's stored steady-state fit (raw pitch, C_D0 0.2332, m_g 70.108, V_g 69.72 L)
    on comet: our model gives the same w, U and alpha on every calibration sample."""
    d = read_flight_csv(test_data / "flight" / "comet-2016-174_ctd.csv")
    ref = np.genfromtxt(test_data / "flight" / "comet-2016-174_gliderflight_steadystate.csv",
                        delimiter=",", names=True)
    k = fm.FlightConstants.from_params(FlightModelParams(
        cd0=0.2332, glider_mass_kg=70.108, glider_volume_m3=69.72e-3, cd1_per_rad2=10.4926))
    al, U, w, _ = fm.steady_glide(fm.NUMPY, k, d.pitch, d.pumped, d.pressure, d.density)
    m = ref["calib_mask"] == 0
    assert m.sum() == 6280
    assert np.max(np.abs(w - ref["w_glider"])[m]) < 1e-3
    assert np.max(np.abs(U - ref["U"])[m]) < 2e-3
    assert np.max(np.abs(al - ref["alpha"])[m]) < 1e-4


def test_thrust_adds_speed_and_neutral_glider_needs_it():
    k = fm.FlightConstants.from_params(FlightModelParams(glider_volume_m3=60 / 1025.0))
    th = math.radians(-20)
    _, U0, w0, _ = fm.steady_glide(FLOAT, k, th, -200e-6, 0.0, 1025.0, 0.0)
    _, U1, w1, _ = fm.steady_glide(FLOAT, k, th, -200e-6, 0.0, 1025.0, 1.0)
    assert U1 > U0 > 0.2 and w1 < w0 < 0
    _, Un, _, _ = fm.steady_glide(FLOAT, k, th, 0.0, 0.0, 1025.0, 0.0)
    assert Un < 1e-6


def _diagram(v, ballast, current=(0.0, 0.0, 0.0)):
    b = DiagramBuilder()
    g = b.AddSystem(GliderFlightModel(v, actuators=False))
    connect_rigid_inputs(b, g, ballast_volume_m3=ballast, current_velocity_ned=current,
                         water_density_kg_m3=1025.0)
    return b.Build(), g


def test_system_settles_on_trim_pitch_and_steady_glide_with_current():
    v = load_vehicle("field")
    fp = dataclasses.replace(v.flight_model, glider_volume_m3=60 / 1025.0,
                             compressibility_per_pa=0.0)
    v = dataclasses.replace(v, flight_model=fp, model="kinematic")
    d, g = _diagram(v, 2.3e-4, current=(0.1, 0.0, 0.0))
    sim = Simulator(d)
    gc = g.GetMyContextFromRoot(sim.get_mutable_context())
    g.set_initial_state(gc, [0, 0, 5, 0, -0.4, 0, 0.3, 0, 0, 0, 0, 0])
    sim.AdvanceTo(300.0)
    x = g.GetOutputPort("state").Eval(gc)
    k = fm.FlightConstants.from_params(fp)
    th = fm.trim_pitch(FLOAT, k, -2.3e-4, 0.0, 0.0)
    al, U, w_up, uh = fm.steady_glide(FLOAT, k, th, -2.3e-4, 0.0, 1025.0)
    assert x[4] == pytest.approx(th, abs=1e-6)
    assert g.GetOutputPort("speed_through_water_m_s").Eval(gc)[0] == pytest.approx(U, rel=1e-5)
    # FRD angle of attack = -gliderflight alpha; the current carries the glider north.
    assert g.GetOutputPort("angle_of_attack_rad").Eval(gc)[0] == pytest.approx(-al, abs=1e-6)
    vn = g.GetOutputPort("velocity_ned").Eval(gc)
    assert vn[0] == pytest.approx(uh + 0.1, rel=1e-4)
    assert vn[2] == pytest.approx(-w_up, rel=1e-4)


@pytest.mark.parametrize("actuators,states,outputs", [(True, 16, 12), (False, 12, 5)])
def test_no_feedthrough_and_scalar_conversion(actuators, states, outputs):
    v = dataclasses.replace(load_vehicle("field"), model="kinematic")
    g = GliderFlightModel(v, actuators=actuators)
    for name in ("state", "position_ned", "velocity_ned") + (
            ("full_state", "battery_position_m", "electrical_power_w") if actuators else ()):
        for i in range(g.num_input_ports()):
            assert not g.HasDirectFeedthrough(i, g.GetOutputPort(name).get_index())
    ad = g.ToAutoDiffXd()
    ctx = ad.CreateDefaultContext()
    assert ctx.num_continuous_states() == states
    sym = g.ToSymbolic()
    assert sym.num_output_ports() == outputs


def _float_kinematic(battery_m, ballast_m3, seconds, z0=5.0, theta0=0.0):
    """comet (kinematic) with fixed actuators from depth z0; returns the depth history."""
    from augdrake.simconfig import make_simulator
    v = load_vehicle("comet")
    b = DiagramBuilder()
    plant = b.AddSystem(GliderFlightModel(v, actuators=False))
    connect_rigid_inputs(b, plant, battery_position_m=battery_m, ballast_volume_m3=ballast_m3,
                         water_density_kg_m3=1004.0)
    d = b.Build()
    sim = make_simulator(d)
    x0 = np.zeros(12)
    x0[2], x0[4] = z0, theta0
    plant.GetMyMutableContextFromRoot(sim.get_mutable_context()).SetContinuousState(x0)
    zs = []
    for t in np.arange(10.0, seconds + 1e-9, 10.0):
        sim.AdvanceTo(t)
        zs.append(plant.GetMyContextFromRoot(sim.get_context()).get_continuous_state_vector()
                  .GetAtIndex(2))
    return np.array(zs), v.hull.radius_m


@pytest.mark.parametrize("battery_m", [-0.02, 0.02])   # nose up (glides up) / nose down (stalls)
def test_buoyant_kinematic_glider_rises_to_the_surface_and_floats(battery_m):
    """A pumped-out glider reaches the surface and floats there (its displaced volume fades
    over one hull radius), whether it can glide up (nose up) or is stalled nose-down (the
    Slocum surface attitude: it rises vertically with the buoyancy the glide cannot carry)."""
    z, band = _float_kinematic(battery_m, -2.3e-4, 1200.0)
    assert z[-1] < 0.5                       # at the surface: the GPS antenna is out
    assert np.all(z > -band)                 # never out of the water
    assert abs(z[-1] - z[-2]) < 1e-3         # and staying there


def test_heavy_kinematic_glider_still_dives_through_the_surface_band():
    z, _ = _float_kinematic(0.02, 2.3e-4, 600.0, z0=0.0, theta0=-0.4)
    assert z[-1] > 30.0
