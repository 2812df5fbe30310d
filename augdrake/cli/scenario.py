"""``augdrake scenario check FILE``: validate a scenario without running it."""

from __future__ import annotations

from ..scenario import load_scenario
from ..simconfig import scenario_simulator_config


def register(sub):
    p = sub.add_parser("scenario", help="work with scenario files")
    ssub = p.add_subparsers(dest="scenario_command", metavar="SUBCOMMAND", required=True)
    c = ssub.add_parser("check", help="validate a scenario (files, missions, DEM coverage) "
                                      "and build its diagram without running it")
    c.add_argument("scenario", nargs="?", help="scenario YAML (default: the built-in one)")
    c.set_defaults(func=run_check)


def run_check(args) -> int:
    from augdrake.diagrams.mission import build_mission_diagram

    scn = load_scenario(args.scenario)
    # DEM coverage, mission waypoints, current data over the whole run, wiring
    diagram, mh = build_mission_diagram(scn, duration_s=scn.duration_s)
    # the settings a run will use (scheme chosen for the plants, RK3 stability cap)
    params = [h.glider.params for h in mh.vehicles.values()]
    sim = scenario_simulator_config(scn, [p.model for p in params], params)
    print(f"scenario '{scn.name}' ({scn.source}): OK")
    print(f"  origin {scn.origin.lat_deg:.5f}, {scn.origin.lon_deg:.5f}; start {scn.start_utc}; "
          f"duration {scn.duration_s / 3600:.2f} h; seed {scn.seed}")
    env = scn.environment
    cur = ("layers: " + ", ".join(f"{l.type}{' ' + l.name if l.name else ''}"
                                  for l in env.current.layers)) if env.current else \
        f"uniform {list(env.current_ned_m_s or (0, 0, 0))} m/s NED"
    print(f"  current: {cur}")
    if mh.bathymetry is not None:
        d = mh.bathymetry.dem
        print(f"  bathymetry: {d.source or 'flat'} ({d.shape[0]} x {d.shape[1]} at {d.res:.1f} m,"
              f" {d.north_max - d.north0:.0f} x {d.east_max - d.east0:.0f} m)")
    for name, h in mh.vehicles.items():
        sensors = ", ".join(h.sensors) or "none"
        m = h.entry.mission
        what = f"slocum {m.slocum.file.name}" if m.slocum else \
            f"open-loop yo {m.yo.climb_to_m}-{m.yo.dive_to_m} m"
        print(f"  vehicle {name}: {h.glider.params.name} ({h.glider.params.model}), {what}, "
              f"range sensors: {sensors}, start N {h.start_ne[0]:.0f} m E {h.start_ne[1]:.0f} m")
    for w in scn.pump_authority_warnings() + scn.actuator_limit_warnings():
        print(f"  WARNING: {w}")
    print(f"  simulator: {sim.integration_scheme}, accuracy {sim.accuracy}, max step "
          f"{sim.max_step_size:.4g} s; diagram has {diagram.num_continuous_states()} continuous "
          "states")
    from augdrake.diagrams.mission import seafloor_warnings
    for w in seafloor_warnings(scn, mh):
        print(f"  warning: {w}")
    return 0
