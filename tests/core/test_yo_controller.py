"""YoController: its actuator_commands vector is the four scalar commands of its mode."""

import numpy as np

from augdrake.layouts import (C_BALLAST_M3, C_BATTERY_M, C_FIN_RAD, C_THRUSTER,
                              ACTUATOR_COMMANDS_SIZE)
from augdrake.systems.yo_controller import CLIMB, DIVE, YoCommands, YoController

SCALARS = {C_BATTERY_M: "battery_position_cmd_m", C_BALLAST_M3: "ballast_volume_cmd_m3",
           C_FIN_RAD: "fin_angle_cmd_rad", C_THRUSTER: "thruster_cmd"}


def test_actuator_commands_follow_the_mode():
    c = YoController(dive_to_m=30.0, climb_to_m=5.0, dive=YoCommands(0.01, 2e-4),
                     climb=YoCommands(-0.01, -2e-4), fin_angle_rad=0.1, thruster_cmd=3.0)
    ctx = c.CreateDefaultContext()
    x = np.zeros(12)
    x[2] = 31.0                                   # past the dive target
    c.get_input_port(0).FixValue(ctx, x)
    port = c.GetOutputPort("actuator_commands")
    assert port.size() == ACTUATOR_COMMANDS_SIZE
    assert list(port.Eval(ctx)) == [0.01, 2e-4, 0.1, 3.0]
    assert not c.HasAnyDirectFeedthrough()
    from pydrake.systems.analysis import Simulator
    sim = Simulator(c, ctx.Clone())
    sim.AdvanceTo(1.0)                            # the cycle at t = 0 inflects
    after = sim.get_context()
    assert after.get_discrete_state(0).GetAtIndex(0) == CLIMB
    assert list(port.Eval(after)) == [-0.01, -2e-4, 0.1, 3.0]
    for i, name in SCALARS.items():
        assert c.GetOutputPort(name).Eval(after)[0] == port.Eval(after)[i]
    assert ctx.get_discrete_state(0).GetAtIndex(0) == DIVE
