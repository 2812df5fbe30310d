"""The trajectory row: ``log_all`` reads only the plant's state and water vector and computes
the other columns itself; they must stay, bit for bit, what the plant's output ports give."""

import math

from pydrake.systems.framework import EventStatus

from augdrake.physics.actuators import drawn_power_w
from augdrake.physics.glider import relative_velocity
from augdrake.run import _Run
from augdrake.scenario import MISSIONS_DIR, load_scenario


def test_row_is_what_the_plant_ports_give(tmp_path):
    # A powered yo in a current: the thrust, the through-water velocities and the angle of
    # attack all differ from their still-water, unpowered values.
    text = (MISSIONS_DIR / "yo_open_loop.yaml").read_text()
    for a, b in (("thruster_cmd: 0.0", "thruster_cmd: 10.0"),
                 ("current_ned_m_s: [0.0, 0.0, 0.0]", "current_ned_m_s: [0.12, -0.07, 0.01]")):
        assert a in text
        text = text.replace(a, b)
    (tmp_path / "s.yaml").write_text(text)
    run = _Run(load_scenario(tmp_path / "s.yaml"), tmp_path / "out", 400.0)
    ok = EventStatus.Succeeded()
    run.mh.install(run.sim, lambda context: ok)
    run.sim.Initialize()
    g = run.handles["glider1"].glider
    cp = g.plant.GetMyContextFromRoot(run.root)
    expected = []
    for t in (37.0, 150.0, 400.0):
        run.sim.AdvanceTo(t)
        run.log_all(t)
        x = g.plant.GetOutputPort("state").Eval(cp)
        ur, vr, wr, _ = relative_velocity(
            math, x, g.plant.GetInputPort("water_at_vehicle").Eval(cp)[:3])
        one = lambda port: port.Eval(cp)[0]   # noqa: E731
        expected.append((
            t, x[0], x[1], x[2], math.degrees(x[3]), math.degrees(x[4]),
            math.degrees(x[5]) % 360.0, ur, vr, wr, -g.velocity_ned.Eval(cp)[2],
            one(g.speed_through_water_m_s), math.degrees(one(g.angle_of_attack_rad)),
            one(g.battery_position_m), one(g.ballast_volume_m3),
            math.degrees(one(g.fin_angle_rad)), one(g.thrust_n),
            drawn_power_w(one(g.electrical_power_w))))
    run.close_logs()
    rows = [line.split(",") for line in
            (tmp_path / "out" / "glider1_trajectory.csv").read_text().splitlines()[1:]]
    assert len(rows) == len(expected)
    for row, want in zip(rows, expected):
        # latitude/longitude (columns 4, 5) come from north/east when the writer flushes
        assert row[:4] + row[6:] == ["%.9g" % v for v in want]
    assert all(w[16] > 0.0 for w in expected[1:])                 # thrust
