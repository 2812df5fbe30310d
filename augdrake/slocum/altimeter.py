"""When the glider pings its altimeter and what it makes of a ping (docs/slocum-firmware-rules.md,
section "Altimeter").

The firmware, not the mission, runs the altimeter: a mission normally leaves ``c_alt_time`` at
sensors_in's -1 (masterdata ``behavior: sensors_in``, ``b_arg: c_alt_time(sec) -1.0``, as the
stock missions do), and the firmware computes its own ping spacing ``x_alt_time`` ("out,
calculated c_alt_time value; <0 altimeter off, =0 as fast as possible, >0 that many seconds
between measurements", masterdata ``x_alt_time``) whenever a behavior needs the altitude. A
``c_alt_time`` >= 0 set by the mission or a ``put`` (the lab test ``put c_alt_time 0``) is
obeyed instead.

Two parts, both called from ``SlocumEngine.step``:

* :func:`process` (sensor processing, step 1 of the cycle): a new ping (``m_raw_altitude``) is
  accepted into ``m_altitude`` / ``m_water_depth`` or rejected with an ``m_altimeter_status``
  code;
* :func:`schedule` (after layered control): ``x_alt_time`` for the next pings, and the spacing
  the altimeter device obeys (:func:`ping_interval`).

Only the controller's altimeter input (``SlocumController``'s ``altimeter_reading``) supplies
raw pings (sensor ``altimeter_ping_time_s``); an engine driven with ``m_altitude`` directly
(unit tests, replays) keeps that value as given.

All state is immutable values on the engine (``alt_*`` attributes, tuples and floats), so an
engine's copy-on-write clone never shares it.
"""

from __future__ import annotations

import math

# the behavior classes, not the engine (which imports this module): no import per call
from .behaviors import DriftAtDepth, Yo
from .behaviors.base import ACTIVE, DS_DIVING

# User settings the rule reads, with their masterdata defaults (twr_r10.5 masterdata,
# "compute_altitude_stuff()", "compute_alt_measure_delay()" and "altimeter.c" sections). A
# mission, autoexec or put overrides them like any sensor.
SETTINGS = {
    "u_alt_reduced_usage_mode": 1.0,         # altimeter on only when necessary
    "u_alt_min_depth": 2.0,                  # how deep the vehicle must be to use altitude
    "u_alt_min_post_inflection_time": 10.0,  # s after an inflection before data are taken
    "u_alt_reqd_good_in_a_row": 3.0,         # good readings in a row before one is accepted
    "u_alt_filter_enabled": 1.0,             # median filter (here: on the water depth)
    "u_alt_measure_secs_prior_inflection": 15.0,   # measure continuously this close to it
    "u_alt_measure_fraction": 0.5,           # in reduced usage: wait this fraction of the
                                             # time till inflection before measuring again
    "u_min_altimeter": 2.0,                  # readings must lie within these (inclusive)
    "u_max_altimeter": 100.0,
    "u_min_water_depth": 0.0,                # m_depth + reading must lie within these
    "u_max_water_depth": 2000.0,
}
# Outputs, present (and so logged in the dba) from the first cycle.
OUTPUTS = {
    "x_alt_time": -1.0, "m_raw_altitude": -1.0, "m_raw_altitude_rejected": 0.0,
    "m_altimeter_status": 2.0, "m_altitude": -1.0, "m_water_depth": -1.0,
    "x_current_target_altitude": -1.0, "m_aground_water_depth": -1.0,
}

# m_altimeter_status codes ("0 is good reading, non-zero means rejected, see
# sensor_processing.h for codes", masterdata m_altimeter_status; the numbering is the
# firmware header's as listed in the operators' references).
GOOD, NOT_DIVING, INFLECTING, POST_INFLECTION, TOO_SHALLOW = 0, 2, 3, 4, 5
SHORT, LONG, WATER_TOO_SHALLOW, WATER_TOO_DEEP, NOT_ENOUGH_IN_A_ROW = 6, 7, 8, 9, 12

PING_TIME = "altimeter_ping_time_s"     # sensor key of a raw ping's time (not a Slocum name)


def init(eng) -> None:
    """Add the rule's settings and outputs to a new engine's sensors (mission values stay)."""
    s = eng.s
    for table in (SETTINGS, OUTPUTS):
        for k, v in table.items():
            s.setdefault(k, v)
    eng.alt_last_ping = -math.inf   # time of the last raw ping processed
    eng.alt_run = ()                # water depths of the last good readings in a row
    eng.alt_fix = None              # (t, depth, altitude, depth rate) of the last accepted one
    eng.alt_wait = False            # reduced usage: pausing after an accepted reading
    eng.alt_dive_start = None       # when the current dive began (post-inflection hold-off)
    # where the behaviors that can want altitude sit in the stack (the list is fixed for the
    # mission; _need runs twice a cycle)
    eng.alt_candidates = tuple(i for i, b in enumerate(eng.behaviors)
                               if isinstance(b, (DriftAtDepth, Yo)))


def _need(eng):
    """(target_altitude, target_depth, fixed_spacing) of the highest-priority active behavior
    that is diving toward an altitude target this cycle, or None. Dives only: readings are
    rejected when not diving (status 2), except drift_at_depth, which pings at its own
    ``alt_time`` while it transits and hovers (masterdata drift_at_depth: ``target_altitude``
    "<=0 disables", ``alt_time`` "time spacing for altimeter pings")."""
    diving = eng.cc_mode.get("depth_state") == DS_DIVING
    behaviors = eng.behaviors
    for i in eng.alt_candidates:
        b = behaviors[i]
        if b.state != ACTIVE:
            continue
        if isinstance(b, DriftAtDepth):
            ta = b.arg(eng, "target_altitude")
            if ta > 0:
                return ta, b.arg(eng, "target_depth"), b.arg(eng, "alt_time")
        elif isinstance(b, Yo) and b.phase == "d" and diving:
            ta = b.p(eng, "target_altitude")
            if ta > 0:
                return ta, b.target_depth(eng), None
    return None


def process(eng) -> None:
    """Sensor processing of this cycle's new ping, if any (cycle step 1)."""
    s = eng.s
    if PING_TIME not in eng.provided:
        # m_altitude given directly: m_water_depth = m_depth + m_altitude (masterdata)
        if s["m_altimeter_status"] == 0:
            s["m_water_depth"] = s["m_depth"] + s["m_altitude"]
        return
    t_ping = s[PING_TIME]
    if not t_ping > eng.alt_last_ping:
        return                          # no new ping since the last cycle
    eng.alt_last_ping = t_ping
    if eng.alt_wait and t_ping > eng.alt_fix[0]:
        # The first ping after a reduced-usage pause. Project rule: "in a row" counts readings,
        # so a pause without readings does not break the row; a rejected reading does.
        eng.alt_wait = False
    raw = s["m_raw_altitude"]
    s["m_raw_altitude_rejected"] = 0.0 if raw >= 0 else 1.0
    code = _reject(eng, raw)
    if code != GOOD:
        eng.alt_run = ()
        s["m_altimeter_status"] = float(code)
        return
    depth = s["m_depth"]
    # The ping was taken at t_ping, up to a cycle ago (the altimeter and the controller run at
    # the same instants, so the controller sees the previous ping): the water depth is the
    # reading plus the depth then, not now (0.8 m apart at 0.2 m/s).
    at_ping = depth - s["m_depth_rate"] * max(eng.t - t_ping, 0.0)
    run = (eng.alt_run + (at_ping + raw,))[-max(1, int(s["u_alt_reqd_good_in_a_row"])):]
    eng.alt_run = run
    if len(run) < max(1, int(s["u_alt_reqd_good_in_a_row"])):
        s["m_altimeter_status"] = float(NOT_ENOUGH_IN_A_ROW)
        return
    # The median of the run's water depths (the bottom does not move as the glider descends,
    # the altitude does), minus the depth now: the altitude of this ping, filtered.
    water = sorted(run)[len(run) // 2] if s["u_alt_filter_enabled"] else run[-1]
    s["m_altitude"] = water - depth
    s["m_water_depth"] = water
    s["m_altimeter_status"] = float(GOOD)
    eng.alt_fix = (eng.t, depth, water - depth, s["m_depth_rate"])
    eng.alt_wait = s["u_alt_reduced_usage_mode"] != 0


def _reject(eng, raw) -> int:
    """The status code of a raw reading (0 good). Not modelled: the pump-moving code (1) and
    the bottom-slope filter (u_max_bottom_slope, 10)."""
    s = eng.s
    depth = s["m_depth"]
    if _need(eng) is None:
        return NOT_DIVING
    if s["x_inflecting"] != 0:
        return INFLECTING
    if eng.alt_dive_start is not None and \
            eng.t - eng.alt_dive_start < s["u_alt_min_post_inflection_time"]:
        return POST_INFLECTION
    if depth < s["u_alt_min_depth"]:
        return TOO_SHALLOW
    if not raw >= 0 or raw > s["u_max_altimeter"]:
        return LONG                     # no echo within range reads as a long reading
    if raw < s["u_min_altimeter"]:
        return SHORT
    if depth + raw < s["u_min_water_depth"]:
        return WATER_TOO_SHALLOW
    if depth + raw > s["u_max_water_depth"]:
        return WATER_TOO_DEEP
    return GOOD


def schedule(eng) -> None:
    """``x_alt_time`` after this cycle's layered control (its behaviors' phases are known)."""
    s = eng.s
    # An abort or an ended mission needs no altitude ("unneeded sensors off", spec 13.2).
    need = _need(eng) if eng.status == "running" else None
    if need is None:
        if eng.alt_dive_start is not None or eng.alt_fix is not None:
            # A dive's readings do not carry into the next dive: a stale low altitude would
            # turn it at once.
            eng.alt_dive_start, eng.alt_fix, eng.alt_run = None, None, ()
            eng.alt_wait = False
        if PING_TIME in eng.provided:
            s["m_altimeter_status"] = float(NOT_DIVING)
        s["x_alt_time"] = -1.0
        s["x_current_target_altitude"] = -1.0
        return
    ta, target_depth, spacing = need
    if eng.alt_dive_start is None:
        eng.alt_dive_start = eng.t
    s["x_current_target_altitude"] = ta
    s["x_alt_time"] = _spacing(eng, ta, target_depth, spacing)


def _spacing(eng, ta, target_depth, spacing) -> float:
    s = eng.s
    if s["m_depth"] < s["u_alt_min_depth"]:
        return -1.0                     # too shallow to use altitude: off until deeper
    if spacing is not None:
        return spacing                  # drift_at_depth's own alt_time
    fix = eng.alt_fix
    if not eng.alt_wait:
        # Not reduced, no accepted reading yet this dive, or a set of readings under way
        # (u_alt_reqd_good_in_a_row of them in a row): as fast as possible.
        return 0.0
    # Reduced usage (masterdata compute_alt_measure_delay): after an accepted reading, wait
    # u_alt_measure_fraction of the estimated time till the inflection, the earlier of the
    # depth and the altitude target, and measure continuously within
    # u_alt_measure_secs_prior_inflection of it. Project rule: the estimate uses the larger of
    # the measured dive rate and f_nominal_dive_rate, so it errs on the early side.
    t_fix, depth_fix, alt_fix, rate_fix = fix
    rate = max(rate_fix, s["f_nominal_dive_rate"])
    to_go = min(target_depth - depth_fix, alt_fix - ta)
    till = to_go / rate
    now_till = till - (eng.t - t_fix)
    if now_till <= s["u_alt_measure_secs_prior_inflection"]:
        return 0.0
    return s["u_alt_measure_fraction"] * till


def ping_interval(eng) -> float:
    """The spacing the altimeter device obeys: a c_alt_time >= 0 of the mission's or a put's,
    else the firmware's x_alt_time."""
    c = eng.s["c_alt_time"]
    return c if c >= 0 else eng.s["x_alt_time"]


# Altitude targets and the dive depth each one belongs to (masterdata yo d_target_altitude /
# d_target_depth, dive_to / drift_at_depth target_altitude / target_depth).
ALTITUDE_TARGETS = {"yo": ("d_target_altitude", "d_target_depth"),
                    "dive_to": ("target_altitude", "target_depth"),
                    "drift_at_depth": ("target_altitude", "target_depth")}


def mission_warnings(mission):
    """(message, file, line, field) for every altitude target of ``mission`` the firmware's
    rule can never act on. c_alt_time is not one of the reasons: the firmware pings on its
    own whenever a dive has an altitude target. The reasons are the acceptance window
    (u_min_altimeter / u_max_altimeter, masterdata "altimeter reading must be between these")
    and u_alt_min_depth ("how deep vehicle must be to use altitude")."""
    def setting(name):
        av = mission.sensors.get(name)
        return av.value if av is not None else SETTINGS[name]

    lo, hi = setting("u_min_altimeter"), setting("u_max_altimeter")
    min_depth = setting("u_alt_min_depth")
    out = []
    for b in mission.behaviors:
        names = ALTITUDE_TARGETS.get(b.name)
        if names is None or names[0] not in b.args:
            continue
        av, dv = b.args[names[0]], b.args.get(names[1])
        if av.ref or not av.value > 0:
            continue
        given = av.file is not None
        where = (av.file, av.line) if given else (b.file, b.line)
        what = f"the {b.name} altitude target ({av.value:g} m{'' if given else ', its default'})"
        if av.value < lo:
            why = (f"is below u_min_altimeter ({lo:g} m): readings that close to the bottom "
                   "are rejected as too short, so it never fires")
        elif av.value > hi:
            why = (f"is beyond u_max_altimeter ({hi:g} m): the reading it needs is rejected "
                   "as too long, so it never fires")
        elif dv is not None and not dv.ref and dv.value <= min_depth:
            why = (f"belongs to a dive to {dv.value:g} m, not deeper than u_alt_min_depth "
                   f"({min_depth:g} m), where the altimeter starts: it never fires")
        else:
            continue
        out.append((f"{what} {why}", *where, names[0]))
    return out
