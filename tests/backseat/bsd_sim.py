"""Shared helpers of the backseat tests: the backseat-driven example scenario as a Drake
simulation, and a cycle hook recording what the mission did."""

from __future__ import annotations

from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
EXAMPLES = REPO / "examples"
SCENARIO = EXAMPLES / "bsd_scenario.yaml"
DRIVER = EXAMPLES / "backseat_driver.py"
INI = EXAMPLES / "bsd_card" / "science" / "config" / "extctl.ini"


def build_sim(log_dir, scenario=SCENARIO):
    from augdrake.diagrams.mission import build_mission_diagram
    from augdrake.scenario import load_scenario
    from augdrake.simconfig import make_simulator, simulator_config_from_dict
    scn = load_scenario(scenario)
    diagram, mh = build_mission_diagram(scn, log_dir=Path(log_dir))
    sim = make_simulator(diagram, simulator_config_from_dict(scn.simulator))
    mh.install(sim)
    return sim, mh


class Recorder:
    """Controller cycle hook: (t, sensors...) after every cycle, and the engine's events."""

    NAMES = ("m_depth", "m_altitude", "u_mission_param_a", "u_mission_param_b",
             "u_mission_param_c", "u_mission_param_d", "u_mission_mode", "sci_generic_a",
             "sci_wants_surface", "c_dive_target_depth", "x_in_surface_dialog", "m_lat",
             "m_lon")

    def __init__(self):
        self.rows = []
        self.events = []

    def before_cycle(self, eng, t):
        pass

    def after_cycle(self, eng, t):
        self.rows.append((t,) + tuple(eng.s.get(n, float("nan")) for n in self.NAMES))
        self.events.extend(eng.events)

    def series(self, name):
        k = 1 + self.NAMES.index(name)
        return [(r[0], r[k]) for r in self.rows]

    def at(self, name, t):
        for tt, v in self.series(name):
            if abs(tt - t) < 1e-6:
                return v
        raise KeyError(t)


def finish(sim, mh, ep, th, t_end):
    """Run to ``t_end`` with a client thread ``th`` on the link, then close the link and the
    mission log and wait for the client."""
    try:
        sim.Initialize()
        sim.AdvanceTo(t_end)
    finally:
        ep.close()
        mh.vehicles["glider1"].controller.close_log()
        th.join(timeout=30)
    assert not th.is_alive()
