"""Drake LeafSystems of augdrake (installed as ``augdrake.systems``).

Port conventions shared by every system (SI units, NED, one name per quantity):

=========================  ====  ==========================================================
port                       size  meaning
=========================  ====  ==========================================================
``state``                  12    [x, y, z, phi, theta, psi, u, v, w, p, q, r]: NED position
                                 (z = depth), Z-Y-X Euler angles, body (FRD) velocities
``position_ned``           3     [north, east, down] of the centre of buoyancy (m)
``velocity_ned``           3     velocity over ground in NED (m/s)
``battery_position_m``     1     battery offset d_b from neutral, + forward (nose down)
``ballast_volume_m3``      1     ballast-water volume V_b, + = water in = heavier (dive).
                                 Slocum's pumped volume (cc, + buoyant) is -V_b x 1e6.
``fin_angle_rad``          1     fin/rudder angle, + turns to starboard
``thrust_n``               1     thruster force along body x (N)
``current_velocity_ned``   3     water velocity at the vehicle, NED (m/s; + down)
``water_density_kg_m3``    1     in-situ density at the vehicle
``*_cmd_*``                      actuator commands in the same units (e.g.
                                 ``battery_position_cmd_m``)
``actuator_commands``      4     the four commands as one vector (augdrake/layouts.py):
                                 controller output, plant input
``actuator_state``         5     battery, ballast, fin, thrust, thruster power (plant output)
``water_at_vehicle``       5     current NED (3), density, seafloor depth (plant input)
=========================  ====  ==========================================================

Systems are named ``<vehicle>/<system>`` in diagrams so several vehicles coexist.
"""


def _cheap_template_scope():
    """pydrake finds the module a TemplateSystem (and each of its scalar-conversion methods)
    is defined in with ``inspect.stack()``, which reads the source lines of every frame on the
    stack: ~80 ms a call and ~1 s of every diagram build here (17 calls, measured with cProfile
    on ``augdrake simulate``). The frame's own globals name the same module."""
    import inspect
    import sys

    from pydrake.common import cpp_template
    from pydrake.systems import scalar_conversion

    def module_of_caller(frame=2):
        f = sys._getframe(frame)        # index 0 is this frame, as inspect.stack()[0] is
        return sys.modules.get(f.f_globals.get("__name__")) or inspect.getmodule(f)

    for mod in (cpp_template, scalar_conversion):
        if hasattr(mod, "_get_module_from_stack"):
            mod._get_module_from_stack = module_of_caller


_cheap_template_scope()
