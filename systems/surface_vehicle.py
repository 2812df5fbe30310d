"""SurfaceVehicle: the kinematic ASV as a Drake system, its builder, and the USBL wiring.

Physics and guidance are ``augdrake.vehicles.surface`` (Drake-free); this system holds the
continuous state ``[north, east, heading, speed]`` and the guidance commands as discrete state
updated every ``guidance_period_s``.

Ports. Inputs: ``target_state`` (12, the followed vehicle's plant state; follow mode only) and
``current_velocity_ned`` (3, the surface current at the ASV; unconnected = still water).
Outputs: ``state`` (12, the glider plant's layout with z = 0 and level attitude, so loggers and
pose converters take either vehicle), ``position_ned`` (3, z = 0), ``velocity_ned`` (3, over
ground), ``transceiver_ned`` (3, the USBL head at ``transducer_depth_m``) and
``waypoint_index`` (1; = number of waypoints once the list is done). ``position_ned`` and
``transceiver_ned`` depend on the state only, so an ``OceanCurrent`` fed from ``position_ned``
can drive ``current_velocity_ned`` without an algebraic loop.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from pydrake.systems.framework import (BasicVector, DiagramBuilder, EventStatus, InputPort,
                                       LeafSystem, OutputPort)
from pydrake.systems.primitives import Demultiplexer

from augdrake import sensors as S
from augdrake.vehicles import surface as sv
from augdrake.vehicles.surface import SurfaceVehicleConfig

_ZERO3 = (0.0, 0.0, 0.0)


class SurfaceVehicle(LeafSystem):
    """Kinematic ASV following waypoints (given in the local frame) or a target vehicle."""

    def __init__(self, cfg: SurfaceVehicleConfig, waypoints_ne=None):
        super().__init__()
        self.cfg = cfg
        self.waypoints = np.asarray(waypoints_ne if waypoints_ne is not None
                                    else np.zeros((0, 2)), float).reshape(-1, 2)
        if cfg.follow is None and len(self.waypoints) == 0:
            raise ValueError("waypoint mode needs at least one waypoint")
        self._xc = self.DeclareContinuousState(sv.NUM_STATES)
        self.target_in = self.DeclareVectorInputPort("target_state", 12)
        self.current_in = self.DeclareVectorInputPort("current_velocity_ned", 3)
        self._xd = self.DeclareDiscreteState(np.zeros(sv.NUM_GUIDANCE))
        self.DeclareInitializationDiscreteUpdateEvent(self._guide)
        self.DeclarePeriodicDiscreteUpdateEvent(cfg.guidance_period_s, 0.0, self._guide)
        xc, xd = self.xc_ticket(), self.xd_ticket()
        cur = self.current_in.ticket()
        self.DeclareVectorOutputPort("state", 12, self._calc_state,
                                     prerequisites_of_calc={xc, xd, cur})
        self.DeclareVectorOutputPort("position_ned", 3, self._calc_position,
                                     prerequisites_of_calc={xc})
        self.DeclareVectorOutputPort("velocity_ned", 3, self._calc_velocity,
                                     prerequisites_of_calc={xc, cur})
        self.DeclareVectorOutputPort("transceiver_ned", 3, self._calc_transceiver,
                                     prerequisites_of_calc={xc})
        self.DeclareVectorOutputPort(
            "waypoint_index", 1,
            lambda c, o: o.SetAtIndex(0, c.get_discrete_state(self._xd)[sv.G_WAYPOINT]),
            prerequisites_of_calc={xd})

    # ---- helpers

    def _current(self, context):
        return self.current_in.Eval(context) if self.current_in.HasValue(context) else _ZERO3

    def _s(self, context):
        return context.get_continuous_state_vector().CopyToVector()

    def _cmd(self, context):
        g = context.get_discrete_state(self._xd).get_value()
        return g[sv.G_HEADING_CMD], g[sv.G_SPEED_CMD]

    def set_initial_state(self, context, north: float, east: float, heading_rad: float = 0.0,
                          speed_m_s: float = 0.0):
        context.SetContinuousState([north, east, heading_rad, speed_m_s])
        context.SetDiscreteState([0.0, heading_rad, speed_m_s])

    # ---- events and dynamics

    def _guide(self, context, xd):
        s = self._s(context)
        g = context.get_discrete_state(self._xd).get_value()
        target = self.target_in.Eval(context) if self.target_in.HasValue(context) else None
        i, h, u = sv.guidance(self.cfg, s[:2], s[sv.S_HEADING], int(g[sv.G_WAYPOINT]),
                              self.waypoints, self._current(context), target)
        xd.get_mutable_vector(self._xd).SetFromVector([float(i), h, u])
        return EventStatus.Succeeded()

    def DoCalcTimeDerivatives(self, context, derivatives):
        h, u = self._cmd(context)
        derivatives.get_mutable_vector().SetFromVector(
            sv.derivatives(self.cfg, self._s(context), h, u, self._current(context)))

    # ---- outputs

    def _calc_state(self, context, out):
        s = self._s(context)
        h, u = self._cmd(context)
        cur = self._current(context)
        r = sv.derivatives(self.cfg, s, h, u, cur)[2]
        out.SetFromVector(sv.state12(s, cur, r))

    def _calc_position(self, context, out):
        s = self._s(context)
        out.SetFromVector([s[0], s[1], 0.0])

    def _calc_velocity(self, context, out):
        s = self._s(context)
        c = self._current(context)
        out.SetFromVector([s[3] * math.cos(s[2]) + c[0], s[3] * math.sin(s[2]) + c[1], 0.0])

    def _calc_transceiver(self, context, out):
        s = self._s(context)
        out.SetFromVector([s[0], s[1], self.cfg.transducer_depth_m])


@dataclass
class SurfaceVehiclePorts:
    name: str
    cfg: SurfaceVehicleConfig
    system: SurfaceVehicle
    waypoints_ne: np.ndarray
    state: OutputPort
    position_ned: OutputPort
    velocity_ned: OutputPort
    transceiver_ned: OutputPort
    waypoint_index: OutputPort
    target_state: InputPort
    current_velocity_ned: InputPort

    def set_initial_state(self, root_context, north: float, east: float,
                          heading_rad: float = 0.0, speed_m_s: float = 0.0):
        """Place the ASV in a root (diagram) context (guidance commands start as the state)."""
        self.system.set_initial_state(self.system.GetMyMutableContextFromRoot(root_context),
                                      north, east, heading_rad, speed_m_s)


def add_surface_vehicle(builder: DiagramBuilder, cfg: SurfaceVehicleConfig, frame, name: str,
                        *, target_state: OutputPort | None = None,
                        current: OutputPort | None = None) -> SurfaceVehiclePorts:
    """Add an ASV named ``<name>/asv``. Waypoints (lat/lon) go through ``frame``.

    ``target_state``: the followed vehicle's ``state`` (required in follow mode).
    ``current``: an OutputPort of surface current (NED, 3). Leave it None to connect the
    returned ``current_velocity_ned`` later, e.g. from an ``OceanCurrent`` fed by this ASV's
    own ``position_ned``; unconnected means still water.
    """
    if cfg.follow is not None and target_state is None:
        raise ValueError(f"{name}: follow mode needs target_state (the followed vehicle's state)")
    wps = sv.waypoints_ne(cfg, frame)
    asv = builder.AddNamedSystem(f"{name}/asv", SurfaceVehicle(cfg, wps))
    if target_state is not None:
        builder.Connect(target_state, asv.target_in)
    if current is not None:
        builder.Connect(current, asv.current_in)
    return SurfaceVehiclePorts(
        name=name, cfg=cfg, system=asv, waypoints_ne=wps,
        state=asv.GetOutputPort("state"), position_ned=asv.GetOutputPort("position_ned"),
        velocity_ned=asv.GetOutputPort("velocity_ned"),
        transceiver_ned=asv.GetOutputPort("transceiver_ned"),
        waypoint_index=asv.GetOutputPort("waypoint_index"),
        target_state=asv.target_in, current_velocity_ned=asv.current_in)


@dataclass
class UsblPorts:
    system: object
    usbl: OutputPort         # the full augdrake.sensors.U_* vector (7)
    valid: OutputPort
    range_m: OutputPort
    bearing_rad: OutputPort  # true bearing from the transceiver, clockwise from north
    depth_m: OutputPort
    north_m: OutputPort      # implied fix of the glider
    east_m: OutputPort
    time_s: OutputPort       # when the ping was taken


def add_usbl(builder: DiagramBuilder, asv: SurfaceVehiclePorts, glider_state: OutputPort,
             glider_name: str, cfg: S.UsblConfig | None = None) -> UsblPorts:
    """A ``Usbl`` (``<glider>/usbl``) pinging ``glider_state`` from the ASV's transceiver, with
    its measurement split into named scalar outputs (``<glider>/usbl_demux``)."""
    from augdrake.systems.nav_sensors import Usbl
    usbl = builder.AddNamedSystem(f"{glider_name}/usbl", Usbl(cfg))
    builder.Connect(glider_state, usbl.GetInputPort("state"))
    builder.Connect(asv.transceiver_ned, usbl.GetInputPort("transceiver_ned"))
    demux = builder.AddNamedSystem(f"{glider_name}/usbl_demux", Demultiplexer(S.USBL_SIZE, 1))
    builder.Connect(usbl.GetOutputPort("usbl"), demux.get_input_port())
    o = demux.get_output_port
    return UsblPorts(usbl, usbl.GetOutputPort("usbl"), o(S.U_VALID), o(S.U_RANGE),
                     o(S.U_BEARING), o(S.U_DEPTH), o(S.U_NORTH), o(S.U_EAST), o(S.U_TIME))
