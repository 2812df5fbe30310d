"""The behaviors the engine flies, one module per family, and the registry from a mission's
behavior name to its class. Behaviors act on the engine passed to each hook (``eng``)."""

from .abend import Abend
from .base import Behavior
from .drift import DriftAtDepth
from .navigation import GotoList, GotoWpt, SetHeading
from .sensors import MissionEnder, NopCmds, NotSimulated, Sample, SensorsIn
from .surface import Surface
from .yo import DiveClimbTo, PrepareToDive, Yo

__all__ = ["BEHAVIOR_CLASSES", "Abend", "Behavior", "DiveClimbTo", "DriftAtDepth", "GotoList",
           "GotoWpt", "MissionEnder", "NopCmds", "NotSimulated", "PrepareToDive", "Sample",
           "SensorsIn", "SetHeading", "Surface", "Yo"]

BEHAVIOR_CLASSES = {
    "abend": Abend, "surface": Surface, "goto_list": GotoList, "goto_wpt": GotoWpt,
    "yo": Yo, "dive_to": DiveClimbTo, "climb_to": DiveClimbTo,
    "prepare_to_dive": PrepareToDive, "sensors_in": SensorsIn, "set_heading": SetHeading,
    "drift_at_depth": DriftAtDepth, "sample": Sample, "nop_cmds": NopCmds,
    "mission_ender": MissionEnder,
}

