"""The behavior base class (spec 9.2 states, spec 7 argument reads) and the codes and small
helpers the behaviors share with the engine (``augdrake.slocum.engine`` re-exports them)."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from ..engine import SlocumEngine

# x_mission_status codes (spec 13.3)
MS_COMPLETED_NORMALLY = -1
MS_IN_PROGRESS = 0
MS_ABORT_STACK_IS_IDLE = 1
MS_ABORT_HEADING_IS_IDLE = 2
MS_ABORT_PITCH_IS_IDLE = 3
MS_ABORT_BPUMP_IS_IDLE = 4
MS_ABORT_DE_PUMP_IS_IDLE = 28
MS_ABORT_OVERDEPTH = 7
MS_ABORT_OVERTIME = 8
MS_ABORT_UNDERVOLTS = 9
MS_ABORT_SAMEDEPTH_FOR = 10
MS_ABORT_USER_INTERRUPT = 11
MS_ABORT_NO_TICKLE = 14
MS_ABORT_DEVICE_ERROR = 16
MS_ABORT_WPT_TOOFAR = 18
MS_ABORT_LEAK = 24
MS_ABORT_VACUUM = 25
MS_ABORT_STALLED = 27
MS_ABORT_NO_ABEND_BEHAVIOR = 31
MS_ABORT_NO_COMMS_TICKLE = 37

ABORT_NAMES = {
    1: "MS_ABORT_STACK_IS_IDLE", 2: "MS_ABORT_HEADING_IS_IDLE", 3: "MS_ABORT_PITCH_IS_IDLE",
    4: "MS_ABORT_BPUMP_IS_IDLE", 7: "MS_ABORT_OVERDEPTH", 8: "MS_ABORT_OVERTIME",
    9: "MS_ABORT_UNDERVOLTS", 10: "MS_ABORT_SAMEDEPTH_FOR", 11: "MS_ABORT_USER_INTERRUPT",
    14: "MS_ABORT_NO_TICKLE", 16: "MS_ABORT_DEVICE_ERROR", 18: "MS_ABORT_WPT_TOOFAR", 24: "MS_ABORT_LEAK",
    25: "MS_ABORT_VACUUM", 27: "MS_ABORT_STALLED", 28: "MS_ABORT_DE_PUMP_IS_IDLE",
    31: "MS_ABORT_NO_ABEND_BEHAVIOR", 37: "MS_ABORT_NO_COMMS_TICKLE",
}

# behavior states (spec 9.2)
UNINITIATED, WAITING, ACTIVE, COMPLETE, MISSION_COMPLETE = 1, 2, 3, 4, 5
STATE_NAMES = {1: "Uninitiated", 2: "Waiting for Activation", 3: "Active", 4: "Complete",
               5: "Mission Complete"}

# depth_state channel values used to detect inflections (Slocum m_depth_state codes)
DS_DIVING, DS_CLIMBING, DS_HOVER = 1, 2, 3

TWO_PI = 2.0 * math.pi


def wrap_pi(a: float) -> float:
    return (a + math.pi) % TWO_PI - math.pi


def wrap_2pi(a: float) -> float:
    return a % TWO_PI


def clip(v: float, lo: float, hi: float) -> float:
    return lo if v < lo else hi if v > hi else v


_REF = object()     # _Static.args: the argument reads a u_mission_param


class _Static:
    """Immutable per-behavior data, shared between engine copies."""

    def __init__(self, spec):
        self.spec = spec
        self.values = {k: av.value for k, av in spec.args.items()}
        self.refs = {k: av.ref for k, av in spec.args.items() if av.ref}
        # each argument's number, or _REF for a u_mission_param reference (read from the
        # sensors at each use): arg() runs ~26 times a cycle, one dict subscript each
        self.args = {k: _REF if k in self.refs else v for k, v in self.values.items()}
        # the codes every sweep reads, as iarg() would give them
        self.start_when, self.stop_when, self.end_action = (
            self._code(n) for n in ("start_when", "stop_when", "end_action"))

    def _code(self, name):
        """0 when the behavior has no such argument; None when it is read each time (a
        u_mission_param reference, or a value that is no integer, which then fails where it
        is read, as before)."""
        if name not in self.values:
            return 0
        try:
            return None if name in self.refs else int(round(self.args[name]))
        except (TypeError, ValueError, OverflowError):
            return None


class Behavior:
    run_at_once = False      # abend, sensors_in, nop_cmds: straight to Active (spec 9.2)

    def __init__(self, spec):
        self.k = _Static(spec)
        self.name = spec.instance
        self.id = spec.index
        self.state = UNINITIATED
        self.t_start: float | None = None      # last activation
        self.t_end: float | None = None        # last end

    def copy(self) -> "Behavior":
        """Independent copy sharing the immutable static data ``k``. A behavior's attributes
        are immutable values (numbers, strings, None, tuples: a waypoint list is a tuple),
        replaced and never changed in place, so a copy of its __dict__ is a deep copy: 0.4 us
        instead of 1.7 us with a scan for containers, for each behavior every cycle.
        tests/slocum/test_engine_closed_loop.py checks the rule on flown missions."""
        new = object.__new__(self.__class__)
        new.__dict__ = self.__dict__.copy()
        return new

    # argument read with u_mission_param dereference every cycle (spec 7)
    def arg(self, eng: "SlocumEngine", name: str) -> float:
        v = self.k.args[name]       # KeyError: the behavior has no such argument
        if v is _REF:
            return eng.s.get(self.k.refs[name], 0.0)
        return v

    def iarg(self, eng, name) -> int:
        return int(round(self.arg(eng, name)))

    def has(self, name) -> bool:
        return name in self.k.values

    def set_state(self, eng, new: int) -> None:
        if new != self.state:
            eng.event(f"behavior {self.name}: STATE {STATE_NAMES[self.state]} -> "
                      f"{STATE_NAMES[new]}")
            self.state = new
            if new == ACTIVE and self.k.refs:
                eng.check_refs(self)

    # hooks
    def init(self, eng) -> None:
        pass

    def can_start(self, eng) -> bool:
        return True

    def on_start(self, eng) -> None:
        pass

    def run(self, eng) -> bool:
        """One Active cycle: write channels; return True if the behavior completed on its own
        (detected before writing, so a completing behavior leaves its channels idle)."""
        return False

    def on_end(self, eng) -> None:
        pass

    def start_code(self, eng) -> int:
        c = self.k.start_when
        return self.iarg(eng, "start_when") if c is None else c

    def stop_code(self, eng) -> int:
        c = self.k.stop_when
        return self.iarg(eng, "stop_when") if c is None else c

    def step(self, eng: "SlocumEngine") -> None:
        t = eng.t
        if self.state == UNINITIATED:
            self.init(eng)
            if self.run_at_once:
                self.set_state(eng, ACTIVE)
                self.t_start = t
                self.on_start(eng)
            else:
                self.set_state(eng, WAITING)
        if self.state == WAITING:
            if self.can_start(eng) and eng.when(self, self.start_code(eng), start=True):
                self.set_state(eng, ACTIVE)
                self.t_start = t
                self.on_start(eng)
        if self.state == ACTIVE:
            sc = self.stop_code(eng)
            if sc != 0 and eng.when(self, sc, start=False):
                self.finish(eng)
                return
            if self.run(eng):
                self.finish(eng)

    def end_action(self, eng) -> int:
        c = self.k.end_action
        return self.iarg(eng, "end_action") if c is None else c

    def finish(self, eng) -> None:
        self.t_end = eng.t
        self.on_end(eng)
        if self.state != ACTIVE:       # on_end may have ended the mission
            return
        if self.end_action(eng) == 2:
            self.set_state(eng, WAITING)
        else:
            self.set_state(eng, COMPLETE)
