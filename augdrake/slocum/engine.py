"""The Slocum onboard controller as a pure-Python engine (spec sections 9-13, 15.1, 15.4).

``SlocumEngine(mission).step(t, sensors)`` runs one control cycle: clocks, sensor processing,
LMC navigation and waypoint metrics, queued inputs (``put``, keystrokes), the layered behavior
sweep with the spec's arbitration, the idle-stack check, and dynamic control (pitch servo on the
battery, heading autopilot on the fin, pump/battery sequencing at inflections, thruster modes).
It returns the ``c_*`` commands in Slocum units. ``actuator_commands`` converts them to the
plant's SI inputs; ``sensors_from_status`` builds the ``m_*`` dictionary from the SI
``glider_status`` vector. The behaviors themselves live in ``augdrake.slocum.behaviors``, one
module per family; this module re-exports their names.

All mutable state lives in the engine object, and ``copy.deepcopy`` copies only that state
(the parsed mission and the geodetic frame are shared), so a Drake Context can hold an engine
as an abstract state value and clone it cheaply. The copy is copy-on-write: a clone shares the
containers with its source until either of them is first changed through the engine's methods
(``step``, ``put``, ``keystroke``, ...), which copies them then. Read an engine you did not
create only through its attributes; write to it only through its methods.
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass

from pyproj.enums import TransformDirection

from ..geo import LocalFrame, utm_to_latlon
from ..status import STATUS_INDEX as SI
from . import altimeter
from . import defaults as D
from .behaviors import (BEHAVIOR_CLASSES, Abend, Behavior, DiveClimbTo, DriftAtDepth,  # noqa: F401
                        GotoList, GotoWpt, MissionEnder, NopCmds, NotSimulated, PrepareToDive,
                        Sample, SensorsIn, SetHeading, Surface, Yo)
# the codes and helpers the behaviors share, importable from here as before
from .behaviors.base import (ABORT_NAMES, ACTIVE, COMPLETE, DS_CLIMBING, DS_DIVING,  # noqa: F401
                             DS_HOVER, MISSION_COMPLETE, MS_ABORT_BPUMP_IS_IDLE,
                             MS_ABORT_DE_PUMP_IS_IDLE, MS_ABORT_DEVICE_ERROR,
                             MS_ABORT_HEADING_IS_IDLE, MS_ABORT_LEAK, MS_ABORT_NO_ABEND_BEHAVIOR,
                             MS_ABORT_NO_COMMS_TICKLE, MS_ABORT_NO_TICKLE, MS_ABORT_OVERDEPTH,
                             MS_ABORT_OVERTIME, MS_ABORT_PITCH_IS_IDLE, MS_ABORT_SAMEDEPTH_FOR,
                             MS_ABORT_STACK_IS_IDLE, MS_ABORT_STALLED, MS_ABORT_UNDERVOLTS,
                             MS_ABORT_USER_INTERRUPT, MS_ABORT_VACUUM, MS_ABORT_WPT_TOOFAR,
                             MS_COMPLETED_NORMALLY, MS_IN_PROGRESS, STATE_NAMES, TWO_PI,
                             UNINITIATED, WAITING, _Static, clip, wrap_2pi, wrap_pi)
from .mission import INVALID_LATLON, Mission, ddmm_to_deg, deg_to_ddmm

# pyproj's enum, not the string it would parse on every call
_INVERSE = TransformDirection.INVERSE

DEFAULT_EPOCH = 1767225600.0       # 2026-01-01T00:00:00Z: m_present_time at t = 0


def utc_code_to_epoch(code: float, year_base: int = 2000) -> float:
    """when_utc_timestamp ``yymmddhhmm`` -> Unix seconds."""
    import calendar
    c = int(round(code))
    mi, c = c % 100, c // 100
    hh, c = c % 100, c // 100
    dd, c = c % 100, c // 100
    mo, yy = c % 100, c // 100
    return float(calendar.timegm((year_base + yy, mo, dd, hh, mi, 0)))


# --------------------------------------------------------------------------------------------
# the engine

# Layers the vehicle file's settings sit above (spec 8.1 defaults, a --masterdata file); an
# autoexec.mi and the mission's own lines stay above them.
_BELOW_VEHICLE = ("default", "masterdata")


LAUNCH_STATE = ("m_water_vx", "m_water_vy", "time_since_surface_s")


def launch_state_sensors(mission: Mission, stored: dict | None = None) -> dict[str, float]:
    """The state the glider holds at launch, to resume a mission as it was being flown:
    ``m_water_vx/vy`` (its depth-averaged current estimate, LMC m/s, spec 15.3) and
    ``time_since_surface_s`` (since its last surfacing: the surfacing timers). ``stored``:
    the deployment's record (scenario ``slocum_state``); an autoexec.mi or mission
    ``sensor:`` line for m_water_vx/vy is applied at load, after it (spec 16), so it wins."""
    out = dict.fromkeys(LAUNCH_STATE, 0.0)
    for k, v in (stored or {}).items():
        if k not in out:
            raise ValueError(f"unknown launch state {k!r} (one of {', '.join(LAUNCH_STATE)})")
        out[k] = float(v)
    for k in ("m_water_vx", "m_water_vy"):
        av = mission.sensors.get(k)
        if av is not None and av.origin not in _BELOW_VEHICLE:
            out[k] = av.value
    return out


def pump_name(deep: bool) -> str:
    """The pump's sensor stem: the deep glider's oil volume or the shallow one's ballast."""
    return "de_oil_vol" if deep else "ballast_pumped"


def pump_limit_cc(s: dict, pumped: str) -> float:
    """``x_<pumped>_max``, which clips every pump command: safety max - dead zone (masterdata:
    "sets x_ limit", lines 1804 and 2054)."""
    return s[f"f_{pumped}_safety_max"] - s[f"f_{pumped}_deadz_width"]


def _initial_sensors(mission: Mission, vehicle_sensors) -> dict[str, float]:
    """Sensor values at load: augdrake's defaults < masterdata < the vehicle file's settings <
    autoexec.mi < the mission's sensor lines (spec 2: autoexec.mi holds "per-glider sensor
    settings (limits, calibrations)", applied before the mission, spec 16)."""
    s = mission.initial_sensors()     # the profile's defaults under the mission's own layers
    for k, v in (vehicle_sensors or {}).items():
        av = mission.sensors.get(k)
        if av is None or av.origin in _BELOW_VEHICLE:
            s[k] = float(v)
    return s


def _cc_names(ch: str) -> tuple[str, str, str, str]:
    return f"cc_final_{ch}_mode", f"cc_final_{ch}_value", f"cc_{ch}_mode", f"cc_{ch}_value"


_CC_NAMES = {ch: _cc_names(ch) for ch in D.CHANNELS}   # built once, not 32 f-strings a cycle
# every channel idle: what the layered sweep starts from (one update, not a store a channel)
_IDLE_MODES = dict.fromkeys(D.CHANNELS, -1)
_IDLE_VALUES = dict.fromkeys(D.CHANNELS, 0.0)


@dataclass
class _Seq:
    """Inflection sequencing state (spec 12.3)."""
    first: str            # "bat" | "pump"
    stage: int
    t_stage: float
    bat: float            # final targets
    pump: float


class SlocumEngine:
    """The glider's control loop. ``step(t, sensors)`` once per ``u_cycle_time``."""

    _SHARED = ("mission", "frame")
    # the mutable containers among the attributes (copied by _own; the behaviors and the
    # inflection sequence are copied there too)
    _CONTAINERS = ("s", "dev_prev", "params_set", "cc_mode", "cc_value", "cc_final_mode_prev",
                   "events", "keys", "pending_puts", "commands", "warned")

    def __init__(self, mission: Mission, *, origin_latlon: tuple[float, float] | None = None,
                 profile: str | None = None, epoch: float = DEFAULT_EPOCH,
                 comms_delay_s: float = 60.0, stack_idle: str = "any",
                 initial_wpt_rule: str = "closest", lmc_rotation: str = "magnetic",
                 device_check: bool = True, thruster_installed: bool = True,
                 vehicle_sensors: dict[str, float] | None = None,
                 launch_state: dict[str, float] | None = None):
        """``profile``: firmware profile (spec 8.2; default: the one the mission was parsed
        with). Open-question switches (spec 20):
        ``stack_idle`` "any" (project rule) or "all" (literal reading of code 1);
        ``initial_wpt_rule`` "closest" or "midpoint" (waypoint after the closest leg
        midpoint) for initial_wpt -2; ``lmc_rotation`` "magnetic" (LMC y = magnetic north) or
        "none". ``device_check``: abort with MS_ABORT_DEVICE_ERROR on uncommanded motion.
        ``thruster_installed``: the vehicle has a thruster (every augdrake vehicle model carries
        one; False disables the surface thruster burst). ``vehicle_sensors``: the glider's own
        settings from its vehicle file (``VehicleParams.slocum_sensors``), a layer between the
        defaults/masterdata and autoexec.mi. ``launch_state``: the state the glider was launched
        in (``launch_state_sensors``: the stored current estimate and surfacing clocks)."""
        profile = profile or mission.profile.name
        for name, v, ok in (("profile", profile, ("twr-10.5", "bsd")),
                            ("stack_idle", stack_idle, ("any", "all")),
                            ("initial_wpt_rule", initial_wpt_rule, ("closest", "midpoint")),
                            ("lmc_rotation", lmc_rotation, ("magnetic", "none"))):
            if v not in ok:
                raise ValueError(f"unknown {name} {v!r} (one of {', '.join(ok)})")
        self.stack_idle_rule = stack_idle
        self.initial_wpt_rule = initial_wpt_rule
        self.lmc_rotation = lmc_rotation
        self.device_check = device_check
        self.thruster_installed = bool(thruster_installed)
        self.dev_prev: dict[str, tuple[float, float]] = {}
        mission.raise_errors()
        self.mission = mission
        self.profile = profile
        self.epoch = float(epoch)
        self.comms_delay_s = comms_delay_s
        self.origin_latlon = origin_latlon
        self.frame: LocalFrame | None = None
        s = _initial_sensors(mission, vehicle_sensors)
        self.params_set = {k for k in mission.sensors if k.startswith("u_mission_param_")}
        launch = launch_state_sensors(mission, launch_state)
        s["m_water_vx"], s["m_water_vy"] = launch["m_water_vx"], launch["m_water_vy"]
        self.since_surface0 = launch["time_since_surface_s"]
        if profile == "bsd":
            s.setdefault("u_mission_mode", 0.0)
        self.s = s
        self.deep = mission.deep_pump
        pumped = pump_name(self.deep)
        self.pump_c, self.pump_m = f"c_{pumped}", f"m_{pumped}"
        s[f"x_{pumped}_max"] = self.pump_max = pump_limit_cc(s, pumped)
        self._devices = self._DEVICES + (("pump", self.pump_m, self.pump_c, 20.0),)
        s["x_battpos_max"] = s["f_battpos_safety_max"] - s["f_battpos_deadzone_width"]
        s["x_fin_max"] = s["f_fin_safety_max"] - s["f_fin_deadzone_width"]
        self.behaviors = [BEHAVIOR_CLASSES.get(b.name, NotSimulated)(b)
                          for b in mission.behaviors]
        self.cc_mode = {ch: -1 for ch in D.CHANNELS}
        self.cc_value = {ch: 0.0 for ch in D.CHANNELS}
        self.cc_final_mode_prev = dict(self.cc_mode)
        self.t: float = 0.0
        self.t0: float | None = None
        self.t_prev: float | None = None
        self.dt: float = 0.0
        self.t_last_surface = 0.0
        self.t_surface_fix: float | None = None
        self.t_surface_end = -1e18
        self.status = "running"         # running | aborting | ended
        self.abort_code: int | None = None
        self.result: int | None = None
        self.provided: frozenset = frozenset()
        self.events: list[tuple[float, str]] = []   # this cycle's events (drained by callers)
        self.stepped = False            # whether the last step() call ran a control cycle
        self.keys: list[str] = []
        self.pending_puts: list[tuple[str, float]] = []
        self.t_last_cycle = -1e18
        self.commands: dict[str, float] = {}
        # dynamic-control state
        self.dir = DS_CLIMBING           # glider starts at the surface
        self.seq: _Seq | None = None
        self.dc_bat = 0.0
        self.dc_pump = 0.0
        self.pitch_mode_prev = -1
        self.pitch_value_prev = None
        self.pitch_err_prev = None
        self.hd_int = 0.0
        self.hd_err_prev = None
        self.t_hardover = -1e18
        self.t_thr = -1e18
        self.thr_on = 0.0
        self.warned: set[str] = set()
        altimeter.init(self)            # the firmware's altimeter rule (slocum/altimeter.py)
        self._shared = False            # containers shared with a clone (copy before writing)

    def __deepcopy__(self, memo):
        # Drake copies abstract state twice per unrestricted update (context -> scratch state,
        # scratch -> context), and only the scratch copy is then stepped. So the copy is lazy:
        # both engines share the containers and whichever is changed first copies them
        # (_own). Every leaf value is immutable (floats, ints, strings, tuples), so that
        # structural copy is a deep copy; the mission and the geodetic frame stay shared.
        new = object.__new__(self.__class__)
        memo[id(self)] = new
        d = self.__dict__.copy()
        d["_shared"] = True
        new.__dict__ = d
        self._shared = True
        return new

    def _own(self) -> None:
        """Before the first change after a copy: make the containers this engine's own. Run
        once a cycle (Drake's scratch copy is stepped), so the containers are named, not
        found by scanning the ~60 attributes (5.9 -> 3.3 us); every other attribute holds an
        immutable value or is shared on purpose (_SHARED), which
        tests/slocum/test_engine_closed_loop.py checks cycle by cycle on flown missions."""
        d = self.__dict__
        for k in self._CONTAINERS:
            d[k] = d[k].copy()
        d["behaviors"] = [b.copy() for b in self.behaviors]
        if self.seq is not None:
            d["seq"] = copy.copy(self.seq)
        self._shared = False

    # ---------------------------------------------------------------- small API
    def event(self, text: str) -> None:
        if self._shared:
            self._own()
        self.events.append((self.t, text))

    def put(self, name: str, value: float) -> None:
        """Console ``put`` / extctl ``$SW``: applied at step 3 of the next cycle."""
        if self._shared:
            self._own()
        self.pending_puts.append((name.lower(), float(value)))

    def keystroke(self, key: str) -> None:
        if key not in ("^C", "^R", "^E", "^P", "^F"):
            raise ValueError(f"unknown keystroke {key!r}")
        if self._shared:
            self._own()
        self.keys.append(key)

    def reread(self) -> bool:
        """^F: re-read the mission's .ma files. b_args and waypoints change, behavior states
        do not (an active goto_list re-picks its waypoint). A re-read that fails or changes
        the behavior list is refused with an event, keeping the old arguments."""
        from ..errors import InputError
        from .mission import load_mission
        if self._shared:
            self._own()
        m = self.mission
        try:
            new = load_mission(m.path, m.mafiles, m.autoexec, masterdata=m.masterdata,
                               profile=m.profile.name)
        except InputError as e:
            self.event(f"^F re-read refused: {e.one_line()}")
            return False
        if [b.name for b in new.behaviors] != [b.k.spec.name for b in self.behaviors]:
            self.event("^F re-read refused: the behavior list changed")
            return False
        self.mission = new
        for b, spec in zip(self.behaviors, new.behaviors):
            b.k = _Static(spec)
            if isinstance(b, GotoList) and b.state != UNINITIATED:
                b.reload(self)
        self.event("^F: argument files re-read")
        return True

    def check_refs(self, b: "Behavior") -> None:
        """A behavior starting with b_args that read a u_mission_param nobody has set (no
        sensor line, no put / extctl $SW yet) flies them as 0: e.g. a servoed pitch of 0,
        which on a climb drives the battery to its forward limit and leaves the thruster
        off. Said once per argument, since it is legal but rarely meant."""
        for arg, ref in b.k.refs.items():
            if ref not in self.params_set:
                self._warn_once(f"ref:{b.name}:{arg}", f"unset reference: {b.name} {arg} "
                                f"reads {ref}, which nothing has set yet: flown as 0")

    def take_key(self) -> str | None:
        if self._shared:
            self._own()
        return self.keys.pop(0) if self.keys else None

    def cmd(self, ch: str, mode: int, value: float) -> None:
        if self._shared:
            self._own()
        self.cc_mode[ch] = mode
        self.cc_value[ch] = value

    @property
    def cycle_time(self) -> float:
        return self.s["u_abort_cycle_time"] if self.status == "aborting" else \
            self.s["u_cycle_time"]

    # ---------------------------------------------------------------- geodesy
    def latlon_to_lmc(self, lat: float, lon: float) -> tuple[float, float]:
        n, e = self.frame._tf.transform(lon, lat)[::-1]
        c, s = math.cos(self._magvar), math.sin(self._magvar)
        return e * c + n * s, -e * s + n * c

    def lmc_to_latlon(self, x: float, y: float) -> tuple[float, float]:
        c, s = math.cos(self._magvar), math.sin(self._magvar)
        e, n = x * c - y * s, x * s + y * c
        lon, lat = self.frame._tf.transform(e, n, direction=_INVERSE)
        return lat, lon

    def waypoint_lmc(self, w) -> tuple[float, float]:
        if w.units == 2:
            return self.latlon_to_lmc(ddmm_to_deg(w.y), ddmm_to_deg(w.x))
        if w.units == 0:
            return (w.x, w.y)
        if w.units == 1:        # spec 6.3: UTM -> lat/lon -> LMC
            return self.latlon_to_lmc(*utm_to_latlon(w.utm_zd, w.utm_zc, w.x, w.y))
        raise ValueError(f"unknown waypoint units {w.units}")

    # ---------------------------------------------------------------- activation codes
    def when(self, b: Behavior, code: int, *, start: bool) -> bool:
        s, t = self.s, self.t
        if code == 0:
            return start
        if code == 1:
            return self.stack_idle()
        if code == 2:
            return self.cc_mode["pitch"] == -1
        if code == 3:
            return self.cc_mode["heading"] == -1
        if code == 4:
            return self.cc_mode["bpump"] == -1 and self.cc_mode["threng"] == -1
        if code == 5:
            return False
        if code in (6, 9, 10):
            # first time: since mission start (spec 10.1), for a surfacing timer since the
            # glider's last surfacing before launch (launch_state time_since_surface_s)
            first = self.t0 - self.since_surface0 if isinstance(b, Surface) else self.t0
            if not start:
                ref = b.t_start
            elif code == 6:
                # "every N s of underwater time" (project rule): count from this behavior's
                # last end or the end of any other surfacing, whichever is later
                ref = max(b.t_end if b.t_end is not None else first, self.t_surface_end)
            else:
                ref = b.t_start if b.t_start is not None else first
            ok = t - ref >= b.arg(self, "when_secs")
            return ok and (code != 10 or self.cc_mode["bpump"] == -1)
        if code == 7:
            return 0 <= s["m_dist_to_wpt"] < b.arg(self, "when_wpt_dist")
        if code == 8:
            return s["x_hit_a_waypoint"] != 0
        if code == 11:
            return s["sci_wants_surface"] != 0
        if code == 12:
            return s["m_present_time"] - s["m_comms_tickle_timestamp"] >= b.arg(self,
                                                                                "when_secs")
        if code == 13:
            return self._utc(b)
        if code == 14:
            return s.get("x_hover_active", 0.0) != 0
        if code == 15:
            if self.profile == "bsd":
                bits = int(b.arg(self, "when_secs")) & int(s["u_mission_mode"])
                return bits != 0 if start else bits == 0
            return s["m_dist_to_wpt"] > b.arg(self, "when_wpt_dist")
        if code == 16:
            return s["m_num_dc_in_segment"] > b.arg(self, "when_num_inflections")
        if code in (17, 18):
            d = s.get("m_dist_to_primary_wpt", -1.0)
            lim = b.arg(self, "when_wpt_dist")
            return 0 <= d < lim if code == 17 else d > lim
        return False

    def _utc(self, b) -> bool:
        ts = b.arg(self, "when_utc_timestamp")
        if ts < 0:
            return False
        try:
            at = utc_code_to_epoch(ts)
        except (ValueError, OverflowError):
            # not a yymmddhhmm date (a backseat's u_mission_param; a literal is refused at
            # load, mission.dtime_problem): never fires, said once per value
            if getattr(b, "bad_utc", None) != ts:
                b.bad_utc = ts
                self.event(f"behavior {b.name}: when_utc_timestamp {ts:.10g} is not a "
                           "yymmddhhmm date/time: ignored")
            return False
        now = self.s["m_present_time"]
        rep = b.arg(self, "when_secs")
        if now < at:
            return False
        if rep == -1:
            return True
        if rep == 0:
            return b.t_start is None
        last = self.epoch + b.t_start if b.t_start is not None else None
        return last is None or now - last >= rep

    def stack_idle(self) -> bool:
        cm = self.cc_mode
        idle = (cm["pitch"] == -1, cm["heading"] == -1, cm["bpump"] == -1)
        return all(idle) if self.stack_idle_rule == "all" else any(idle)

    # ---------------------------------------------------------------- mission state
    def abort(self, code: int, why: str = "") -> bool:
        if self._shared:
            self._own()
        if self.status == "running":
            self.status = "aborting"
            self.abort_code = code
            self.s["x_cycle_time"] = self.s["u_abort_cycle_time"]
            self.event(f"ABORT {code} {ABORT_NAMES.get(code, '')}: {why} "
                       f"(at depth {self.s['m_depth']:.1f} m)")
        return False

    def end_mission(self, code: int, why: str = "") -> None:
        if self.status == "ended":
            return
        if self._shared:
            self._own()
        self.status = "ended"
        self.result = code
        self.s["x_mission_status"] = float(code)
        self.event(f"MISSION ENDED status {code} "
                   f"{'MS_COMPLETED_NORMALLY' if code == -1 else ABORT_NAMES.get(code, '')}: "
                   f"{why}")

    def surfaced(self) -> None:
        self.t_last_surface = self.t

    @property
    def running(self) -> bool:
        return self.status != "ended"

    # ---------------------------------------------------------------- the cycle
    def step(self, t: float, sensors: dict[str, float]) -> dict[str, float]:
        """One control cycle at simulation time ``t`` (s) with measured ``m_*`` values."""
        if self.status == "aborting" and t - self.t_last_cycle < self.cycle_time - 1e-9:
            self.events = []
            self.stepped = False
            return self.commands        # the abort sequence runs on a 15 s cycle
        if self._shared:
            self._own()
        self.events = []
        self.stepped = True
        s = self.s
        self.t = t
        self.dt = 0.0 if self.t_prev is None else t - self.t_prev
        self.t_prev = t
        self.t_last_cycle = t
        # 1. clocks and sensor processing
        for k, v in sensors.items():
            if v == v:                  # NaN = not updated this cycle: keep the last value
                s[k] = v
        first = self.t0 is None
        if first:
            self.provided = frozenset(sensors)
            self._start(t)
        s["m_present_time"] = self.epoch + t
        s["m_present_secs_into_mission"] = t - self.t0
        s["m_cycle_number"] += 1
        s["m_depth"] = max(0.0, s["m_depth"])
        altimeter.process(self)
        s["x_hit_a_waypoint"] = 0.0
        self._navigation(first)
        self._comms()
        # 3. inputs received since the last cycle. The dead-man clear comes first, so a mode
        # word the BSD asserted during the last cycle holds for this one and lapses only if it
        # is not re-asserted.
        if self.profile == "bsd" and s["u_mission_mode_clear"] != 0:
            s["u_mission_mode"] = 0.0
        for name, value in self.pending_puts:
            s[name] = value
            self.params_set.add(name)
        self.pending_puts = []
        # 4. layered control
        if self.status == "running":
            self._layered_control()
        altimeter.schedule(self)
        if self.status == "running" and self.device_check:
            self._check_devices()
        # 5. dynamic control
        if self.status == "aborting":
            self._abort_sequence()
        elif self.status == "ended":
            self._ended_posture()
        else:
            self._dynamic_control()
        s["x_inflecting"] = 1.0 if self.seq is not None else 0.0
        self._surfacing_flags()
        self.commands = {
            "c_battpos": s["c_battpos"], self.pump_c: s[self.pump_c], "c_fin": s["c_fin"],
            "c_thruster_on": s["c_thruster_on"], "c_heading": s["c_heading"],
            "c_pitch": s["c_pitch"], "x_inflecting": s["x_inflecting"],
            "x_mission_status": s["x_mission_status"],
        }
        return self.commands

    def _surfacing_flags(self):
        """m_surfacing: climbing to the surface (a surface behavior's substate 1, or the
        abort sequence below u_reqd_depth_at_surface); m_surface_depth_reached: a surfacing
        has reached u_reqd_depth_at_surface (substates 2 and later, or the abort at the top;
        masterdata "True if we've reached u_reqd_depth_at_surface"); x_in_gliderdos: the
        mission has ended and the glider is at the GliderDOS prompt (spec 13.2, 16)."""
        s = self.s
        sub = s["x_surface_substate"]
        top = s["m_depth"] <= s["u_reqd_depth_at_surface"]
        up = self.status != "running"           # aborting, or ended (at the surface)
        s["m_surfacing"] = 1.0 if sub == 1 or (self.status == "aborting" and not top) else 0.0
        s["m_surface_depth_reached"] = 1.0 if sub >= 2 or (up and top) else 0.0
        s["x_in_gliderdos"] = 1.0 if self.status == "ended" else 0.0

    def _start(self, t):
        s = self.s
        self.t0 = t
        s["m_mission_start_time"] = self.epoch + t
        # a glider launched some time after its last surfacing (launch_state): its comms
        # tickle and watchdog are that old already (spec 11.1 no_cop/no_comms_tickle_for,
        # 10.1 code 12)
        s["m_comms_tickle_timestamp"] = self.epoch + t - self.since_surface0
        self.t_last_surface = t - self.since_surface0
        s["x_mission_status"] = float(MS_IN_PROGRESS)
        self.event(f"mission {self.mission.name} started")
        if self.origin_latlon is None:
            for la, lo in (("m_gps_lat", "m_gps_lon"), ("m_lat", "m_lon")):
                if s[la] != INVALID_LATLON and s[lo] != INVALID_LATLON and \
                        (la != "m_gps_lat" or s["m_gps_status"] == 0):
                    self.origin_latlon = (ddmm_to_deg(s[la]), ddmm_to_deg(s[lo]))
                    break
        if self.origin_latlon is None:
            self.event("no position at mission start: LMC origin set to 0 N 0 E")
            self.origin_latlon = (0.0, 0.0)
        self.frame = LocalFrame(*self.origin_latlon)
        self._magvar = s["m_gps_mag_var"] if self.lmc_rotation == "magnetic" else 0.0
        if not any(b.k.spec.name == "abend" for b in self.behaviors):
            self.abort(MS_ABORT_NO_ABEND_BEHAVIOR, "mission has no abend behavior")

    def _navigation(self, first):
        s = self.s
        self._magvar = s["m_gps_mag_var"] if self.lmc_rotation == "magnetic" else 0.0
        if s["m_lat"] != INVALID_LATLON and s["m_lon"] != INVALID_LATLON:
            s["m_x_lmc"], s["m_y_lmc"] = self.latlon_to_lmc(ddmm_to_deg(s["m_lat"]),
                                                            ddmm_to_deg(s["m_lon"]))
            s["x_lmc_xy_source"] = 3.0 if s["m_gps_status"] == 0 else 2.0
        vx, vy = s["m_water_vx"], s["m_water_vy"]
        s["m_water_vel_mag"] = math.hypot(vx, vy)
        s["m_water_vel_dir"] = wrap_2pi(math.atan2(vx, vy))
        if s["m_depth"] > s["u_reqd_depth_at_surface"] and s["m_speed"] > 0:
            a = s["u_avg_speed_alpha"]
            s["m_avg_speed"] = (1 - a) * s["m_avg_speed"] + a * s["m_speed"]

    def _comms(self):
        """Default comms model (spec 16) unless the caller provides m_console_cd."""
        s = self.s
        if "m_console_cd" not in self.provided:
            at_surface = s["m_depth"] <= s["u_reqd_depth_at_surface"]
            if at_surface and s["m_gps_status"] == 0 and self.t_surface_fix is None:
                self.t_surface_fix = self.t
            if not at_surface:
                self.t_surface_fix = None
            s["m_console_cd"] = 1.0 if (self.t_surface_fix is not None and self.t
                                        - self.t_surface_fix >= self.comms_delay_s) else 0.0
        if s["m_console_cd"] != 0:
            s["m_comms_tickle_timestamp"] = s["m_present_time"]

    def _layered_control(self):
        cm, cv = self.cc_mode, self.cc_value
        if len(cm) == len(_IDLE_MODES):     # the firmware's channels only (the usual case)
            cm.update(_IDLE_MODES)
            cv.update(_IDLE_VALUES)
        else:
            for ch in cm:
                cm[ch] = -1
                cv[ch] = 0.0
        for b in reversed(self.behaviors):
            b.step(self)
            if self.status != "running":
                return
        s = self.s
        for ch, m in cm.items():
            final_mode, final_value, mode, value = _CC_NAMES.get(ch) or _cc_names(ch)
            m, v = float(m), cv[ch]
            s[final_mode] = m
            s[final_value] = v
            s[mode] = m
            s[value] = v
        self.cc_final_mode_prev = dict(cm)
        # idle-stack abort (spec 9.3): pitch, heading and buoyancy must be commanded
        if cm["heading"] == -1:
            self.abort(MS_ABORT_HEADING_IS_IDLE, "nobody commands heading")
        elif cm["pitch"] == -1:
            self.abort(MS_ABORT_PITCH_IS_IDLE, "nobody commands pitch")
        elif cm["bpump"] == -1:
            self.abort(MS_ABORT_DE_PUMP_IS_IDLE if self.deep else MS_ABORT_BPUMP_IS_IDLE,
                       "nobody commands buoyancy")

    # tolerances of the uncommanded-motion check: (measured, commanded, tolerance)
    _DEVICES = (("battery", "m_battpos", "c_battpos", 0.1),
                ("fin", "m_fin", "c_fin", 0.05))

    def _check_devices(self):
        """Uncommanded motor motion (project rule): a motor that had settled on its command
        and moves away from it by more than twice its tolerance while the command did not
        change is a device fault -> MS_ABORT_DEVICE_ERROR (16)."""
        s = self.s
        for name, m_name, c_name, tol in self._devices:
            if m_name not in self.provided:
                continue
            m, c = s[m_name], s[c_name]
            prev = self.dev_prev.get(name)
            self.dev_prev[name] = (m, c)
            if prev is None:
                continue
            pm, pc = prev
            if c == pc and abs(pm - pc) <= tol and abs(m - c) > 2 * tol:
                self.abort(MS_ABORT_DEVICE_ERROR, f"uncommanded {name} motion: {m_name} "
                           f"{pm:.3g} -> {m:.3g} with {c_name} held at {c:.3g}")
                return

    # ---------------------------------------------------------------- dynamic control
    def _clip_bat(self, v):
        m = self.s["x_battpos_max"]
        return clip(v, -m, m)

    def pump_at_max(self) -> bool:
        """The buoyancy pump is within its settling tolerance (10 cc, as at inflections) of
        its positive limit; without a measured pump, assumed there."""
        if self.pump_m not in self.provided:
            return True
        return self.s[self.pump_m] >= self.pump_max - 10.0

    def _clip_pump(self, v):
        return clip(v, -self.pump_max, self.pump_max)

    def _pitch_guess(self, pitch: float) -> float:
        s = self.s
        return self._clip_bat((pitch - s["f_pitch_battpos_cal_b"]) / s["f_pitch_battpos_cal_m"])

    def _warn_once(self, key, text):
        if key not in self.warned:
            self.warned.add(key)
            self.event(text)

    def _dynamic_control(self):
        s, cm, cv = self.s, self.cc_mode, self.cc_value
        # direction and inflection detection
        ds = cm["depth_state"]
        flipped = ds in (DS_DIVING, DS_CLIMBING) and ds != self.dir
        if flipped:
            mem = "c_climb_battpos" if self.dir == DS_CLIMBING else "c_dive_battpos"
            if self.dir in (DS_DIVING, DS_CLIMBING) and self.pitch_mode_prev == 3:
                s[mem] = s["c_battpos"]     # servo memory: what held this pitch last time
            old_dir = self.dir
            self.dir = ds
        # buoyancy target
        bm, bv = cm["bpump"], cv["bpump"]
        if bm in (0, 1, 2, 3):
            if bm in (0, 1):
                self._warn_once(f"bpump{bm}", f"bpump mode {bm} not implemented: flown as "
                                "absolute (mode 2)")
            if bm == 0:
                # Autoballast's value is the *total* ballast swing (masterdata:
                # c_autoballast_volume "stores the user specified total amt of ballast",
                # converged when c_climb_bpump - c_dive_bpump reaches it): its fallback (spec
                # 12.1) starts from that total split evenly, -half diving, +half climbing.
                bv = abs(bv) / 2.0 * (-1.0 if ds == DS_DIVING else 1.0)
            self.dc_pump = self._clip_pump(bv)
        elif bm == 5:
            self._warn_once("bpump5", "bpump mode 5 (speed) not implemented: holding")
        # pitch target
        pm, pv = cm["pitch"], cv["pitch"]
        new_pitch_cmd = pm != self.pitch_mode_prev or pv != self.pitch_value_prev or flipped
        if pm == 1:
            self.dc_bat = self._clip_bat(pv)
        elif pm == 2 and new_pitch_cmd:
            s["c_pitch"] = pv
            self.dc_bat = self._pitch_guess(pv)
        elif pm == 3:
            s["c_pitch"] = pv
            if new_pitch_cmd:
                mem = s["c_dive_battpos" if pv < 0 else "c_climb_battpos"]
                if s["u_use_pitch_servo_memory"] != 0 and mem != 1000.0:
                    self.dc_bat = self._clip_bat(mem)
                else:
                    self.dc_bat = self._pitch_guess(pv)
                self.pitch_err_prev = None
            elif self.seq is None:
                self._pitch_servo()
        elif pm == 4:
            self._warn_once("pitch4", "pitch mode 4 (fluid pumped) not implemented: holding")
        self.pitch_mode_prev, self.pitch_value_prev = pm, pv
        # inflection sequencing
        if flipped and old_dir in (DS_DIVING, DS_CLIMBING):
            newer = self.dc_bat > s["c_battpos"]
            bat_first = (newer if self.dir == DS_CLIMBING else not newer)
            self.seq = _Seq("bat" if bat_first else "pump", 0, self.t, self.dc_bat,
                            self.dc_pump)
            self.event(f"inflection to {'climb' if self.dir == DS_CLIMBING else 'dive'}: "
                       f"{'battery' if bat_first else 'pump'} first")
            if s["u_hd_fin_ap_inflection_holdoff"] >= 0:
                self.hd_int = 0.0
        if self.seq is not None:
            self._sequence()
        else:
            s["c_battpos"] = self.dc_bat
            s[self.pump_c] = self.dc_pump
        s["dc_c_battpos"] = self.dc_bat
        s["dc_" + self.pump_c] = self.dc_pump
        self._heading_control()
        self._thruster_control()

    def _reached(self, which: str) -> bool:
        s = self.s
        if which == "bat":
            if "m_battpos" not in self.provided:
                return True
            return abs(s["m_battpos"] - s["c_battpos"]) < 0.05
        if self.pump_m not in self.provided:
            return True
        return abs(s[self.pump_m] - s[self.pump_c]) < 10.0

    def _sequence(self):
        s, q = self.s, self.seq
        q.bat, q.pump = self.dc_bat, self.dc_pump
        order = (q.first, "pump" if q.first == "bat" else "bat")
        moving = order[q.stage]
        if moving == "bat":
            s["c_battpos"] = q.bat
        else:
            s[self.pump_c] = q.pump
        timeout = 120.0 if moving == "bat" else 900.0
        if self._reached(moving) or self.t - q.t_stage > timeout:
            if q.stage == 0:
                q.stage, q.t_stage = 1, self.t
                if order[1] == "bat":
                    s["c_battpos"] = q.bat
                else:
                    s[self.pump_c] = q.pump
            else:
                self.seq = None

    def _pitch_servo(self):
        """Battery PD servo on pitch error (spec 12.2)."""
        s = self.s
        err = s["m_pitch"] - s["c_pitch"]
        s["m_pitch_error"] = err
        derr = 0.0
        if self.pitch_err_prev is not None and self.dt > 0:
            derr = (err - self.pitch_err_prev) / self.dt
        self.pitch_err_prev = err
        if abs(err) <= s["u_pitch_ap_deadband"]:
            return
        if "m_battpos" in self.provided and abs(s["m_battpos"] - s["c_battpos"]) > 0.05:
            return                        # battery still moving
        frac = -s["u_pitch_ap_gain"] * err + s["u_pitch_ap_dgain"] * derr
        step = clip(frac * s["x_battpos_max"], -s["u_pitch_max_delta_battpos"],
                    s["u_pitch_max_delta_battpos"])
        self.dc_bat = self._clip_bat(self.dc_bat + step)

    def _heading_control(self):
        s, m, v = self.s, self.cc_mode["heading"], self.cc_value["heading"]
        fmax = s["x_fin_max"]
        if m in (1, 5):
            c_hdg = wrap_2pi(v + (s["m_water_vel_dir"] if m == 5 else 0.0))
            s["c_heading"] = c_hdg
            e = wrap_pi(s["m_heading"] - c_hdg)
            dt = self.dt
            de = 0.0 if self.hd_err_prev is None or dt <= 0 else wrap_pi(e - self.hd_err_prev) / dt
            self.hd_err_prev = e
            s["m_hdg_error"], s["m_hdg_derror"] = e, de
            if abs(e) <= s["u_heading_deadband"] and abs(de) <= s["u_heading_rate_deadband"]:
                return
            holdoff = (self.t - self.t_hardover < s["u_hd_fin_ap_hardover_holdoff"]
                       or (self.seq is not None and s["u_hd_fin_ap_inflection_holdoff"] >= 0))
            if holdoff:
                self.hd_int = 0.0
            else:
                self.hd_int += e * dt
            s["m_hdg_ierror"] = self.hd_int
            u = (s["u_hd_fin_ap_gain"] * e + s["u_hd_fin_ap_igain"] * self.hd_int
                 - s["u_hd_fin_ap_dgain"] * de)
            if abs(u) >= 1.0:
                self.t_hardover = self.t
                self.hd_int = 0.0
            s["c_fin"] = -fmax * clip(u, -1.0, 1.0) + s["f_fin_offset"]
        elif m == 4:
            s["c_fin"] = clip(v, -fmax, fmax)
            self.hd_int, self.hd_err_prev = 0.0, None
        elif m in (2, 3):
            self._warn_once("hdg23", f"heading mode {m} (roll) not simulated: fin centred")
            s["c_fin"] = 0.0

    def _thruster_control(self):
        s, m, v = self.s, self.cc_mode["thruster"], self.cc_value["thruster"]
        t = self.t
        wrong_pitch = (self.dir == DS_DIVING and s["m_pitch"] > 0) or \
            (self.dir == DS_CLIMBING and s["m_pitch"] < 0 and s["m_depth"] > 1.0)
        if m in (-1, 0, 99) or (self.seq is not None and s["u_thruster_inflection_holdoff"]):
            s["c_thruster_on"] = 0.0 if m != 99 else s["c_thruster_on"]
            if m in (-1, 0):
                self.thr_on = 0.0
            return
        if m == 1:
            self.thr_on = clip(v, 0.0, 100.0)
        elif m == 2:
            self.thr_on = clip(v * s["f_thruster_max_v"] / max(s["m_battery"], 1e-3), 0.0, 100.0)
        elif m in (3, 4, 5) and t - self.t_thr >= s["u_thruster_ap_period"]:
            self.t_thr = t
            d = s["u_ap_thruster_delta_cmd"]
            if m == 3:            # depth rate (m/s, > 0 down)
                err = v - s["m_depth_rate"]
                if abs(err) > 0.02:
                    self.thr_on += d if (err > 0) == (v > 0) else -d
            elif m == 4:          # power (W)
                target = clip(v, s["f_thruster_power_min"], s["f_thruster_power_max"])
                err = target - s["m_thruster_power"]
                if abs(err) > 0.5:
                    self.thr_on += d if err > 0 else -d
            else:                 # horizontal speed through water
                err = v - s["m_speed"]
                if abs(err) > 0.02:
                    self.thr_on += d if err > 0 else -d
            self.thr_on = clip(self.thr_on, 0.0, 100.0)
        s["c_thruster_on"] = 0.0 if wrong_pitch else self.thr_on

    def _abort_sequence(self):
        s = self.s
        s[self.pump_c] = self.pump_max
        ab = s["u_abort_c_battpos"]
        s["c_battpos"] = self._clip_bat(ab) if ab != 1000.0 else -s["x_battpos_max"]
        s["c_fin"] = 0.0
        s["c_thruster_on"] = 0.0
        s["c_gps_on"] = 1.0
        s["c_air_pump"] = 1.0
        s["c_pressure_time"] = 0.0
        self.seq = None
        if s["m_depth"] <= s["u_reqd_depth_at_surface"]:
            self.end_mission(self.abort_code, "abort sequence reached the surface")
            s["x_mission_status"] = float(self.abort_code)

    def _ended_posture(self):
        s = self.s
        s[self.pump_c] = self.pump_max
        if self.abort_code is None:
            s["c_battpos"] = s["x_battpos_max"]
        s["c_fin"] = 0.0
        s["c_thruster_on"] = 0.0
        self.seq = None


# --------------------------------------------------------------------------------------------
# the boundary to the SI plant

INCH = 0.0254


def actuator_commands(engine: SlocumEngine, cmds: dict[str, float] | None = None, *,
                      thruster_command: str = "voltage", thruster_command_max: float = 20.0):
    """(battery_position_cmd_m, ballast_volume_cmd_m3, fin_angle_cmd_rad, thruster_cmd) from
    the engine's c_* commands: battery + forward; ballast V_b + heavier (= -pumped cc * 1e-6);
    fin + starboard. ``thruster_cmd`` is in the vehicle thruster's command units
    (``ThrusterParams.command``): "voltage" -> volts = c_thruster_on % of m_battery, "power" ->
    watts = c_thruster_on % of ``thruster_command_max``; clipped to 0..thruster_command_max."""
    c = engine.commands if cmds is None else cmds
    pct = c["c_thruster_on"] * 0.01
    if thruster_command == "voltage":
        thr = pct * engine.s["m_battery"]
    elif thruster_command == "power":
        thr = pct * thruster_command_max
    else:
        raise ValueError(f"thruster_command must be 'voltage' or 'power', not "
                         f"{thruster_command!r}")
    return (c["c_battpos"] * INCH, -c[engine.pump_c] * 1e-6, c["c_fin"],
            clip(thr, 0.0, thruster_command_max))


def _ddmm(v: float) -> float:
    """A position in DDMM; NaN (no position) is the glider's invalid-position sentinel."""
    return INVALID_LATLON if v != v else deg_to_ddmm(v)


def sensors_from_status(status) -> dict[str, float]:
    """The m_* sensor dictionary (Slocum units) from the SI ``glider_status`` vector."""
    # one conversion to Python floats, then plain list reads (numpy item reads cost ~5x more)
    g = status.tolist() if hasattr(status, "tolist") else [float(v) for v in status]
    alt = g[_S_ALT]
    alt_ok = g[_S_ALT_VALID] > 0.5 and alt == alt
    gps_ok = g[_S_GPS_VALID] > 0.5 and g[_S_GPS_LAT] == g[_S_GPS_LAT]
    pumped = -g[_S_BALLAST] * 1e6
    return {
        "m_depth": g[_S_DEPTH],
        "m_pressure": g[_S_PRESSURE] * 1e-5,
        "m_altitude": alt if alt_ok else -1.0,
        "m_altimeter_status": 0.0 if alt_ok else 1.0,
        "m_roll": g[_S_ROLL],
        "m_pitch": g[_S_PITCH],
        "m_heading": wrap_2pi(g[_S_MAG_HEADING]),
        "m_hdg_rate": g[_S_YAW_RATE],
        "m_depth_rate": g[_S_DEPTH_RATE],
        "m_speed": g[_S_SPEED],
        "m_lat": _ddmm(g[_S_DR_LAT]),
        "m_lon": _ddmm(g[_S_DR_LON]),
        "m_gps_lat": _ddmm(g[_S_GPS_LAT]),
        "m_gps_lon": _ddmm(g[_S_GPS_LON]),
        "m_gps_status": 0.0 if gps_ok else 1.0,
        "m_water_vx": g[_S_WATER_VX],
        "m_water_vy": g[_S_WATER_VY],
        "m_fin": g[_S_FIN],
        "m_battpos": g[_S_BATTPOS] / INCH,
        "m_de_oil_vol": pumped,
        "m_ballast_pumped": pumped,
        "m_thruster_power": g[_S_THRUSTER_W],
        "xs_true_lat": _ddmm(g[_S_TRUE_LAT]),
        "xs_true_lon": _ddmm(g[_S_TRUE_LON]),
    }


(_S_DEPTH, _S_PRESSURE, _S_ALT, _S_ALT_VALID, _S_ROLL, _S_PITCH, _S_MAG_HEADING, _S_YAW_RATE,
 _S_DEPTH_RATE, _S_SPEED, _S_DR_LAT, _S_DR_LON, _S_GPS_LAT, _S_GPS_LON, _S_GPS_VALID,
 _S_WATER_VX, _S_WATER_VY, _S_FIN, _S_BATTPOS, _S_BALLAST, _S_THRUSTER_W, _S_TRUE_LAT,
 _S_TRUE_LON) = (SI[k] for k in (
     "depth_m", "pressure_pa", "altitude_m", "altitude_valid", "roll_rad", "pitch_rad",
     "magnetic_heading_rad", "yaw_rate_rad_s", "depth_rate_m_s", "speed_m_s", "dr_lat_deg",
     "dr_lon_deg", "gps_lat_deg", "gps_lon_deg", "gps_valid", "water_vx_m_s", "water_vy_m_s",
     "fin_angle_rad", "battery_position_m", "ballast_volume_m3", "thruster_power_w",
     "true_lat_deg", "true_lon_deg"))
