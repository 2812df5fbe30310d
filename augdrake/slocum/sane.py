"""Whether a value written into a running mission is one the engine can fly (issue 23).

The mission parser checks the values a mission file gives; a backseat (extctl ``$SW``, spec
17.4) or a console ``put`` changes sensors while the mission runs, and a u_mission_param
reaches every b_arg that refers to it (spec 7, 18) without those checks. A value that the
glider's own tables call out of range, or that no glider quantity can have (1e30 as a DDMM
latitude, 1e300 radians), is refused before it is applied: ``check_write`` says why, or None.

The magnitude limits are project rules, far beyond any real setting and far below what
breaks the arithmetic (pyproj returns inf for a waypoint 1e30 m away, float(int) overflows
past 1e308).
"""

from __future__ import annotations

import math

from .mission import Waypoint, waypoint_problem

# |value| limits by unit label (masterdata units). Anything else: GENERIC.
GENERIC = 1.0e10                 # above every epoch time in s (1.8e9 in 2027) and every mask
_UNIT_LIMIT = {
    "m": 2.0e7,                  # half the Earth's circumference: any distance or depth
    "rad": 4.0 * math.pi,        # two turns either way: any heading, pitch or fin angle
    "enum": 2.0 ** 31,           # a C int on the glider
    "bool": 2.0 ** 31,
    "byte": 255.0,
}
MODE_WORD_MAX = 2 ** 31 - 1      # u_mission_mode is a bit word: the glider's 32-bit int


def check_value(value: float, unit: str = "X", *, lo=None, hi=None, choices=None) -> str | None:
    """Problem with ``value`` for a quantity in ``unit`` (and the table's lo/hi/choices)."""
    if not math.isfinite(value):
        return f"{value!r} is not a finite number"
    lim = _UNIT_LIMIT.get(unit, GENERIC)
    if abs(value) > lim:
        return f"{value:g} is beyond +-{lim:g} {unit}"
    if choices is not None and (value != round(value) or int(value) not in choices):
        return f"{value:g} is not one of the codes {' '.join(str(c) for c in choices)}"
    if lo is not None and value < lo:
        return f"{value:g} is below the minimum {lo:g} {unit}"
    if hi is not None and value > hi:
        return f"{value:g} is above the maximum {hi:g} {unit}"
    return None


def _arg_now(b, arg: str, sensors: dict) -> float:
    """The value a behavior's b_arg has this cycle (its reference dereferenced, spec 7)."""
    av = b.args.get(arg)
    if av is None:
        return 0.0
    return sensors.get(av.ref, 0.0) if av.ref else av.value


def _check_waypoint(b, arg: str, value: float, sensors: dict, units=None) -> str | None:
    """goto_wpt's target in its wpt_units (spec 6.1, 6.3, 11.4). A new ``wpt_units``: the
    target it would make of the current wpt_x/wpt_y."""
    if arg == "wpt_units":
        for xy in ("wpt_x", "wpt_y"):
            why = _check_waypoint(b, xy, _arg_now(b, xy, sensors), sensors, round(value))
            if why:
                return f"with wpt_units {value:g}, {xy} {why}"
        return None
    units = int(round(_arg_now(b, "wpt_units", sensors))) if units is None else units
    if units not in (0, 1, 2):
        return None         # the code itself is checked against the table's choices
    # one coordinate, by the rule the engine applies to a target in flight
    axis = "x" if arg == "wpt_x" else "y"
    return waypoint_problem(Waypoint(value, value, units), axis)


def _check_angle(b, arg: str, value: float, sensors: dict) -> str | None:
    """(X) arguments that are angles in the mode the behavior flies them in."""
    if arg.endswith("pitch_value"):
        # spec 12.2: use_pitch 2 and 3 take a pitch angle (rad); 1 a battery position
        use = int(round(_arg_now(b, arg[:-len("pitch_value")] + "use_pitch", sensors)))
        if use in (2, 3) and abs(value) > math.pi / 2:
            return f"pitch {value:g} rad is beyond +-pi/2 (use_pitch {use})"
    elif b.name == "set_heading" and arg == "heading_value":
        return check_value(value, "rad")      # spec 11.9: every use_heading mode is in rad
    return None


def check_arg(profile, b, arg: str, value: float, sensors: dict) -> str | None:
    """Problem with ``value`` as behavior ``b``'s (a BehaviorSpec) b_arg ``arg``."""
    adef = profile.behaviors.get(b.name, {}).get(arg)
    if adef is not None:
        why = check_value(value, adef.unit, lo=adef.lo, hi=adef.hi, choices=adef.choices)
    else:
        why = check_value(value, b.args[arg].unit)
    if why is None and b.name == "goto_wpt" and arg in ("wpt_x", "wpt_y", "wpt_units"):
        why = _check_waypoint(b, arg, value, sensors)
    return why or _check_angle(b, arg, value, sensors)


def check_write(mission, name: str, value: float, sensors: dict, unit: str = "X") -> str | None:
    """Problem with setting sensor ``name`` to ``value`` in a running ``mission``, or None.

    A u_mission_param is checked as every b_arg that refers to it; ``u_mission_mode`` must be a
    bit word; any other sensor by its masterdata unit (else ``unit``, e.g. extctl.ini's)."""
    name = name.lower()
    if name == "u_mission_mode":
        if not math.isfinite(value) or value != round(value) or \
                not 0 <= value <= MODE_WORD_MAX:
            return f"{value:g} is not a mode word (an integer 0..{MODE_WORD_MAX})"
        return None
    for b in mission.behaviors:
        for arg, av in b.args.items():
            if av.ref == name:
                why = check_arg(mission.profile, b, arg, value, sensors)
                if why:
                    return f"{b.name} {arg}: {why}"
    sd = mission.profile.sensors.get(name)
    return check_value(value, sd.unit if sd is not None else unit)
