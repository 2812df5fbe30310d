"""Seafloor contact: neither plant passes through the bottom (DEM or flat), a glider driven into
it rests there, and the firmware's responses follow (the yo's hover timeout; with that off,
abend's samedepth_for abort). The contact terms are exactly zero off the bottom and the
compiled float physics equals the Python one in contact."""

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder

from augdrake.physics import compiled
from augdrake.physics import flight_model as fmp
from augdrake.physics import glider as phys
from augdrake.physics.scalar import FLOAT, GENERIC
from augdrake.slocum import engine as E
from augdrake.vehicles.params import load_vehicle

sys.path.insert(0, str(Path(__file__).parents[1] / "slocum"))
from seafloor_runs import fly, write_card, write_scenario  # noqa: E402

REPO = Path(__file__).resolve().parents[2]


def _constants():
    p = load_vehicle("field")
    c = phys.GliderConstants.from_params(p)
    comet = load_vehicle("comet")
    k = fmp.FlightConstants.from_params(comet.flight_model, comet.gravity_m_s2).replace(
        belly=comet.hull.radius_m)
    return c, k


def _states(rng, n, depth):
    for _ in range(n):
        x = rng.normal(size=12) * np.array([50, 50, 0, .2, .3, 3, .1, .03, .05, .03, .03, .03])
        x[2] = depth + rng.uniform(-0.1, 0.1)
        x[4] = -abs(x[4])
        x[6] = abs(x[6]) + 0.1
        yield x, rng.uniform(-.02, .02), rng.uniform(-2.5e-4, 2.5e-4)


def test_contact_terms_are_exactly_zero_off_the_bottom():
    c, k = _constants()
    for x, b, vb in _states(np.random.default_rng(1), 100, 20.0):
        args = (list(x), b, vb, 0.1, 0.0, (0.1, 0.0, 0.0), 1024.0)
        for f, kk in ((phys.glider_derivatives, c), (fmp.flight_derivatives, k)):
            free = f(FLOAT, kk, *args)
            assert f(FLOAT, kk, *args, 25.0) == free          # 5 m below: bit-identical
            assert f(FLOAT, kk, *args, phys.NO_BOTTOM) == free


def test_contact_pushes_up_and_stops_sliding():
    c, k = _constants()
    x = [0, 0, 10.0 - c.belly + 0.005, 0, -0.4, 0, 0.3, 0, 0.05, 0, 0, 0]   # 5 mm into it
    free = phys.glider_derivatives(FLOAT, c, x, 0.01, 2e-4, 0, 0, (0, 0, 0), 1024.0)
    on = phys.glider_derivatives(FLOAT, c, x, 0.01, 2e-4, 0, 0, (0, 0, 0), 1024.0, 10.0)
    R = phys.rotation_body_to_ned(FLOAT, x[3], x[4], x[5])
    dv = np.array(on[6:9]) - np.array(free[6:9])
    acc_ned = np.array(R).reshape(3, 3) @ dv
    assert acc_ned[2] < -0.5            # pushed up (NED z is down)
    assert acc_ned[0] < -0.05           # friction against the forward (north) motion
    # the kinematic model: position rate has no downward part, the penetration is pushed out
    xk = list(x)
    xk[2] = 10.0 - k.belly + 0.02
    onk = fmp.flight_derivatives(FLOAT, k, xk, 0.0, 2e-4, 0, 0, (0, 0, 0), 1024.0, 10.0)
    assert onk[2] < 0 and abs(onk[0]) < 1e-12 and abs(onk[1]) < 1e-12


@pytest.mark.skipif(not compiled.enabled(), reason="numba unavailable/disabled")
def test_compiled_contact_equals_python():
    c, k = _constants()
    for module, name, kk in ((phys, "glider_derivatives", c), (fmp, "flight_derivatives", k)):
        fast = compiled.compile_module(module, [name], stripped=["check_euler"])[name]
        rec = compiled.as_record(kk)
        for x, b, vb in _states(np.random.default_rng(2), 200, 10.0 - 0.11):
            ref = np.array(getattr(module, name)(FLOAT, kk, x.tolist(), b, vb, 0.1, 0.0,
                                                 (0.1, 0.0, 0.0), 1024.0, 10.0))
            got = np.array(fast(rec, x, b, vb, 0.1, 0.0, np.array([0.1, 0.0, 0.0]), 1024.0,
                                10.0))
            np.testing.assert_allclose(got, ref, rtol=1e-10, atol=1e-12)


def test_contact_is_scalar_generic():
    from pydrake.autodiffutils import AutoDiffXd
    c, k = _constants()
    x = [0, 0, 10.0 - c.belly + 0.004, 0, -0.4, 0, 0.3, 0, 0.05, 0, 0, 0]
    for f, kk in ((phys.glider_derivatives, c), (fmp.flight_derivatives, k)):
        ref = f(FLOAT, kk, x, 0.01, 2e-4, 0, 0, (0, 0, 0), 1024.0, 10.0)
        xad = [AutoDiffXd(v, np.eye(12)[i]) for i, v in enumerate(x)]
        ad = f(GENERIC, kk, xad, 0.01, 2e-4, 0, 0, (0, 0, 0), 1024.0, AutoDiffXd(10.0))
        np.testing.assert_allclose([v.value() for v in ad], ref, rtol=1e-12, atol=1e-12)
        # the normal force stiffens the vertical mode: d(zdot-dot)/dz is large and negative
        assert all(np.isfinite(v.derivatives()).all() for v in ad)


def _plant_on_bottom(kind, seconds=300.0):
    """One plant, heavy and nose down, over a 10 m bottom (constant inputs, still water at the
    vehicle's reference density; comet's flight model is calibrated in the Baltic, 1005)."""
    from augdrake.diagrams.glider import connect_rigid_inputs
    from augdrake.systems.flight_model import GliderFlightModel
    from augdrake.systems.glider_dynamics import GliderDynamics
    p = load_vehicle("field" if kind == "dynamic" else "comet")
    b = DiagramBuilder()
    cls = GliderDynamics if kind == "dynamic" else GliderFlightModel
    plant = b.AddSystem(cls(p, actuators=False))
    connect_rigid_inputs(b, plant, battery_position_m=0.01, ballast_volume_m3=2.3e-4,
                         water_density_kg_m3=p.reference_density_kg_m3
                         if kind == "dynamic" else 1005.0, seafloor_depth_m=10.0)
    sim = Simulator(b.Build())
    from augdrake.simconfig import default_simulator_config
    from pydrake.systems.analysis import ApplySimulatorConfig
    ApplySimulatorConfig(default_simulator_config(), sim)
    x0 = np.zeros(12)
    x0[2], x0[4], x0[6], x0[8] = 8.0, -0.45, 0.3, 0.1
    ctx = plant.GetMyMutableContextFromRoot(sim.get_mutable_context())
    ctx.SetContinuousState(x0)
    zs = []
    for t in np.arange(1.0, seconds, 1.0):
        sim.AdvanceTo(t)
        zs.append(plant.GetMyContextFromRoot(sim.get_context()).get_continuous_state_vector()
                  .CopyToVector())
    return p.hull.radius_m, np.array(zs)


@pytest.mark.parametrize("kind", ["dynamic", "kinematic"])
def test_plant_comes_to_rest_on_the_bottom(kind):
    r, xs = _plant_on_bottom(kind)
    belly = xs[:, 2] + r
    assert belly.max() < 10.0 + (0.03 if kind == "kinematic" else 0.015)   # never through
    last = xs[-60:]
    assert np.all(np.abs(last[:, 2] + r - 10.0) < 0.02)      # resting on it
    # at rest over ground: the last minute moves less than 5 cm. (In a current it can be
    # dragged: the hull's drag at 0.1 m/s exceeds the friction on a glider 2-3 N heavy.)
    assert np.hypot(*(last[-1, :2] - last[0, :2])) < 0.05


def _scenario_check(scn):
    return subprocess.run([sys.executable, "-m", "augdrake.cli.main", "scenario", "check",
                           str(scn)], capture_output=True, text=True, cwd=REPO)


def test_bad_mission_rests_on_the_bottom_until_the_dive_times_out(tmp_path):
    # dive target 30 m, no altitude target, 10 m of water (masterdata yo defaults: the dive
    # half ends after d_stop_when_hover_for 180 s of hovering, the glider climbs off)
    card = write_card(tmp_path / "card", dive=30, alt=-1)
    v, cols, log, out = fly(tmp_path, card, duration=1200)
    assert v["seafloor_contacts"] >= 3 and v["seconds_on_seafloor"] > 3 * 150
    assert v["min_bottom_clearance_m"] > -0.015 and v["max_depth_m"] < 10.0
    ends = [ln for ln in log if "dive ended by hover/stall timeout" in ln]
    assert len(ends) >= 3
    # on the bottom the dba shows it: depth constant, no depth rate, the aground depth kept
    on = (cols["m_depth"] > 9.7)
    assert on.sum() > 100 and np.std(cols["m_depth"][on]) < 0.05
    assert np.all(np.abs(cols["m_depth_rate"][on & (np.roll(on, 2) & np.roll(on, -2))]) < 0.05)
    assert 9.7 < cols["m_aground_water_depth"][-1] < 10.0
    # the first contact to the dive's end: 180 s of hovering counted on the bottom
    t_touch = cols["t"][np.argmax(on)]
    t_end = float(ends[0].split()[1])
    assert 180.0 <= t_end - t_touch <= 180.0 + 12.0
    assert v["abort_code"] is None
    # and scenario check warns before the run
    r = _scenario_check(tmp_path / "scenario.yaml")
    assert r.returncode == 0 and "yo_4 dives to 30 m" in r.stdout and "no altitude" in r.stdout


def test_scenario_check_warns_of_an_altitude_target_without_altimeter(tmp_path):
    card = write_card(tmp_path / "card", dive=30, alt=3)
    r = _scenario_check(write_scenario(tmp_path, card, altimeter=False))
    assert r.returncode == 0 and "yo_4 dives to 30 m" in r.stdout
    assert "no altimeter is configured" in r.stdout
    # with one, the altitude target stops the dive: nothing to warn about
    r = _scenario_check(write_scenario(tmp_path, card))
    assert r.returncode == 0 and "warning" not in r.stdout


def test_bad_mission_without_hover_timeouts_aborts_samedepth(tmp_path):
    # the same with the yo's hover/stall timeouts off: abend's samedepth_for (1800 s, checked
    # every samedepth_for_sample_time 30 s) aborts; the abort sequence lifts it to the surface
    card = write_card(tmp_path / "card", dive=30, alt=-1,
                      yo="    b_arg: d_stop_when_hover_for(sec) -1\n"
                         "    b_arg: d_stop_when_stalled_for(sec) -1")
    v, cols, log, out = fly(tmp_path, card, duration=2400)
    assert v["abort_code"] == E.MS_ABORT_SAMEDEPTH_FOR and v["mission_result"] == 10
    assert v["seafloor_contacts"] == 1 and v["seconds_on_seafloor"] > 1800
    t_touch = cols["t"][np.argmax(cols["m_depth"] > 9.7)]
    t_abort = next(float(ln.split()[1]) for ln in log if "ABORT 10" in ln)
    assert 1800.0 < t_abort - t_touch <= 1800.0 + 30.0 + 30.0
    assert v["final_depth_m"] < 2.0                    # the abort brought it up


def test_kinematic_glider_rests_on_the_bottom(tmp_path):
    card = write_card(tmp_path / "card", dive=30, alt=-1)
    v, cols, log, out = fly(tmp_path, card, duration=900, vehicle="verification",
                            kinematic=True)
    assert v["seafloor_contacts"] >= 2 and v["min_bottom_clearance_m"] > -0.03
    assert any("dive ended by hover/stall timeout" in ln for ln in log)


def test_open_loop_yo_rests_on_the_dem_bottom(tmp_path):
    # every mission diagram: the open-loop yo (no firmware) told to dive to 40 m in 13-16 m
    scn = tmp_path / "yo.yaml"
    scn.write_text("""name: yo_bottom
origin: {lat_deg: 41.545, lon_deg: -70.69}
start_utc: "2021-04-10T14:52:00Z"
duration_s: 600
vehicles:
  - name: g
    vehicle: verification
    start: {north_m: 0.0, east_m: 0.0, depth_m: 0.5, heading_deg: 90.0}
    mission:
      yo:
        dive_to_m: 40.0
        climb_to_m: 3.0
        dive: {battery_position_m: 0.0091, ballast_volume_m3: 1.576e-4}
        climb: {battery_position_m: -0.0095, ballast_volume_m3: -1.576e-4}
environment:
  bathymetry: {}
outputs: {plots: false, netcdf: false, sample_period_s: 4.0}
""")
    from augdrake.run import run_scenario
    from augdrake.scenario import load_scenario
    run_scenario(load_scenario(scn), tmp_path / "out", progress=False, plots=False)
    v = json.loads((tmp_path / "out" / "summary.json").read_text())["vehicles"]["g"]
    assert v["seafloor_contacts"] == 1 and v["seconds_on_seafloor"] > 300
    assert v["min_bottom_clearance_m"] > -0.015
    assert math.isfinite(v["max_depth_m"]) and 12.0 < v["max_depth_m"] < 17.0
