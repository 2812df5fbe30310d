"""The paper's six verification cases (spec glider-model.md section 4, Table 1).

Each case drives the 6-DOF plant directly with constant (case 6: sinusoidal) battery offset and
ballast inputs and a constant 1.0 N thrust from rest for 60 s, as the reference table did.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import Sine

from .simconfig import make_simulator, simulator_config_from_dict
from .vehicles.params import VehicleParams, load_vehicle

BALLAST = 1.576e-4
BATTERY = 0.017995


@dataclass(frozen=True)
class Case:
    battery_m: float
    ballast_m3: float
    battery_sine_amplitude_m: float = 0.0  # case 6: d_b = A sin(t/4)


CASES = {
    "1": Case(0.0, 0.0), "2": Case(0.0, -BALLAST), "3": Case(0.0, BALLAST),
    "4": Case(-BATTERY, 0.0), "5": Case(BATTERY, 0.0), "6": Case(0.0, -BALLAST, 0.03),
}

# Spec section 4: pitch peak (deg), pitch at 60 s (deg), x(60), z(60) (m; NED, z down).
REFERENCE = {
    "1": dict(pitch_peak_deg=-0.10, pitch_60_deg=0.0, x_60_m=20.5, z_60_m=0.0),
    "2": dict(pitch_peak_deg=17.4, pitch_60_deg=13.3, x_60_m=22.2, z_60_m=-6.4),
    "3": dict(pitch_peak_deg=-18.2, pitch_60_deg=-13.9, x_60_m=23.0, z_60_m=6.8),
    "4": dict(pitch_peak_deg=26.9, pitch_60_deg=24.9, x_60_m=18.5, z_60_m=-8.5),
    "5": dict(pitch_peak_deg=-27.1, pitch_60_deg=-24.9, x_60_m=18.5, z_60_m=8.5),
    "6": dict(pitch_min_deg=-38.0, pitch_max_deg=56.0, x_60_m=11.4, z_60_m=-5.3),
}
THRUST_N = 1.0
# The paper's cases are deep-water runs "from the origin"; they start well below the free
# surface (which would otherwise lift half the hull out of the water) and report depth
# relative to the start.
START_DEPTH_M = 100.0
DURATION_S = 60.0
SAMPLE_S = 0.05


def run_case(case: Case, params: VehicleParams | None = None, duration=DURATION_S,
             sample=SAMPLE_S):
    """Simulate one case; returns (t, x) with x the 12-state at each sample time."""
    from augdrake.diagrams.glider import connect_rigid_inputs
    from augdrake.systems.glider_dynamics import GliderDynamics

    params = params or load_vehicle("verification")
    b = DiagramBuilder()
    # The paper's cases impose the actuators' positions and the thrust: the rigid body alone.
    plant = b.AddNamedSystem("plant", GliderDynamics(params, actuators=False))
    battery = (b.AddSystem(Sine(case.battery_sine_amplitude_m, 0.25, 0.0, 1)).get_output_port(0)
               if case.battery_sine_amplitude_m else case.battery_m)
    connect_rigid_inputs(b, plant, battery_position_m=battery, ballast_volume_m3=case.ballast_m3,
                         thrust_n=THRUST_N, water_density_kg_m3=params.reference_density_kg_m3)
    diagram = b.Build()
    # Reference-quality integration: the table is a model check, not a speed test.
    sim = make_simulator(diagram, simulator_config_from_dict(
        {"integration_scheme": "runge_kutta3", "accuracy": 1e-7, "max_step_size": sample}))
    ctx = sim.get_mutable_context()
    plant_ctx = plant.GetMyMutableContextFromRoot(ctx)
    x0 = np.zeros(12)
    x0[2] = START_DEPTH_M
    plant_ctx.SetContinuousState(x0)
    ts = np.arange(0.0, duration + 1e-9, sample)
    xs = np.empty((len(ts), 12))
    for i, t in enumerate(ts):
        sim.AdvanceTo(t)
        xs[i] = plant_ctx.get_continuous_state_vector().CopyToVector()
    xs[:, 2] -= START_DEPTH_M
    return ts, xs


def summarize(t, x, case_id: str) -> dict:
    pitch = np.degrees(x[:, 4])
    out = dict(pitch_60_deg=float(pitch[-1]), x_60_m=float(x[-1, 0]), z_60_m=float(x[-1, 2]))
    i = int(np.argmax(np.abs(pitch)))
    out.update(pitch_peak_deg=float(pitch[i]), pitch_peak_time_s=float(t[i]))
    if case_id == "6":
        out.update(pitch_min_deg=float(pitch.min()), pitch_max_deg=float(pitch.max()))
    return out


def run_table1(params: VehicleParams | None = None, cases=None):
    """All cases: {case_id: (summary, (t, x))}."""
    results = {}
    for cid in cases or CASES:
        t, x = run_case(CASES[cid], params)
        results[cid] = (summarize(t, x, cid), (t, x))
    return results


def within_tolerance(case_id: str, s: dict) -> dict:
    """Spec tolerances for cases 1-5: positions within 3 % (0.1 m when the reference is 0),
    pitch within 0.5 deg."""
    ref = REFERENCE[case_id]
    ok = {}
    for k in ("x_60_m", "z_60_m"):
        ok[k] = abs(s[k] - ref[k]) <= max(0.03 * abs(ref[k]), 0.1)
    for k in ("pitch_peak_deg", "pitch_60_deg"):
        ok[k] = abs(s[k] - ref[k]) <= 0.5
    return ok


