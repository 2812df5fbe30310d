"""Range sensors on a test bench: a NavigationSuite carrying only what a test needs."""

import numpy as np
from pydrake.systems.primitives import ConstantVectorSource

from augdrake import layouts as L
from augdrake.geo import LocalFrame
from augdrake.systems.navigation import NavigationConfig, NavigationSuite


def add_sensor_suite(b, state, grid, *, altimeter=None, dvl=None, query=None, current=None,
                     ranging="raycast", name="glider", frame=LocalFrame(41.5, -70.7)):
    """A NavigationSuite carrying these range sensors on ``state`` (an OutputPort), wired to
    SceneGraph's ``query`` port if given, still actuators, and ``current`` (NED) if given."""
    suite = b.AddNamedSystem(f"{name}/navigation", NavigationSuite(
        NavigationConfig(), frame, altimeter=altimeter, dvl=dvl, grid=grid, ranging=ranging,
        name=name))
    b.Connect(state, suite.GetInputPort("state"))
    act = b.AddSystem(ConstantVectorSource(np.zeros(L.ACTUATOR_STATE_SIZE)))
    b.Connect(act.get_output_port(), suite.GetInputPort("actuator_state"))
    if query is not None:
        b.Connect(query, suite.GetInputPort("query_object"))
    if current is not None:
        w = b.AddSystem(ConstantVectorSource(np.r_[np.asarray(current, float), 1025.0, np.nan]))
        b.Connect(w.get_output_port(), suite.GetInputPort("water_at_vehicle"))
    return suite


def read(suite, root, port):
    """The value of one of ``suite``'s output ports in the root context ``root``."""
    return suite.GetOutputPort(port).Eval(suite.GetMyContextFromRoot(root))
