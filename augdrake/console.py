"""A GliderDOS-like console on a running simulation (spec section 16), as a Python API and as
text commands (``augdrake console`` reads them from a terminal while the simulation runs).

    con = Console(simulator, mission_handles, "glider1")
    con.report("m_depth", "m_altitude")      # printed every cycle   (report ++ m_depth ...)
    con.run(600)                             # advance 600 s          (run 600)
    con.get("m_depth")                       #                        (get m_depth)
    con.put("u_mission_param_a", 6.0)        # applied next cycle     (put u_mission_param_a 6)
    con.key("^R")                            # resume at the dialog   (^R)
    con.set_current(0.3, 90.0)               # uniform 0.3 m/s toward east (current 0.3 90)
    con.loadmission("sci_on.mi")             # a sensor-only file's settings (loadmission ...)
    con.start_missions("stock.mi")           # after a mission ended      (run stock.mi,
                                             #                  sequence a.mi b.mi)

``put`` and keystrokes go through the controller's cycle hook, so they reach the mission at
step 3 of the next control cycle, exactly like a pilot typing on the glider; the engine keeps
keystrokes until a dialog reads them (``^C`` at a dialog ends the mission, ``^R`` resumes,
``^E`` extends, ``^F`` re-reads the .ma files). ``abort`` ends the dive with
MS_ABORT_USER_INTERRUPT (the glider flies its abort sequence to the surface). ``current`` changes
the water current on the fly (replace or add a uniform current, or restore the scenario's),
ramped in over 60 s of simulated time by default: a step of ~1 m/s in the current stalls the
6-DOF plant's error-controlled integrator.

Threads: ``run`` may be called in one thread while ``execute``/``put``/``key``/``get``/``stop``
are called from another (the terminal); commands that touch the Drake Context are queued and
applied by the simulation thread between its one-cycle ``AdvanceTo`` chunks.
"""

from __future__ import annotations

import math
import queue
import shlex
import threading
import time
from collections import deque
from pathlib import Path
from typing import Callable

import numpy as np

from .errors import InputError, stop_reason

KEYS = ("^C", "^R", "^E", "^P", "^F")

HELP = """commands:
  report ++ NAME...   print sensors every cycle      report -- NAME...   stop printing them
  report clearall     stop all reports               report list         what is reported
  get NAME            one sensor now                 put NAME VALUE      set a sensor (next cycle)
  ^C ^R ^E ^P ^F      keystrokes (dialog: ^C end mission, ^R resume, ^E extend, ^F re-read)
  abort               end the dive now (MS_ABORT_USER_INTERRUPT, abort sequence to the surface)
  current SPEED TOWARD_DEG      uniform current (m/s, toward deg true; ramped in over 60 s)
  current add SPEED TOWARD_DEG  add a uniform current to the scenario's
  current off         back to the scenario's current
  run [SECONDS]       advance the simulation (all of it without SECONDS)
  run FILE.mi         start a mission once the last one ended, and advance
  sequence FILE.mi... run missions one after the other
  loadmission FILE.mi apply a file's sensor lines (sci_on.mi, setpitch.mi ...)
  stop                pause the simulation           status              time, mission, depth,
                                                     progress (realtime factor, ETA)
  help                this text                      quit                end the session"""


class _Uniform:
    def __init__(self, v_ned):
        self.v = np.asarray(v_ned, float)

    def velocity_ned(self, t, n, e, d):
        return self.v


class _Added:
    def __init__(self, base, v_ned):
        self.base, self.v = base, np.asarray(v_ned, float)

    def velocity_ned(self, t, n, e, d):
        return np.asarray(self.base.velocity_ned(t, n, e, d), float) + self.v


class _Ramp:
    """From one current field to another over ``ramp_s`` starting at ``t0``: a step in the
    current is a step in the water-relative velocity, which the stiff 6-DOF plant (added
    mass, roll mode) would have to resolve with tiny steps; real currents change gradually."""

    def __init__(self, old, new, t0: float, ramp_s: float):
        self.old, self.new, self.t0, self.ramp_s = old, new, t0, ramp_s

    def velocity_ned(self, t, n, e, d):
        w = 1.0 if self.ramp_s <= 0 else min(1.0, max(0.0, (t - self.t0) / self.ramp_s))
        if w >= 1.0:
            return self.new.velocity_ned(t, n, e, d)
        a = np.asarray(self.old.velocity_ned(t, n, e, d), float)
        return a + w * (np.asarray(self.new.velocity_ned(t, n, e, d), float) - a)


class _Inputs:
    """The controller cycle hook: queued puts/keys in, report lines and snapshots out."""

    def __init__(self, console: "Console"):
        self.c = console
        self.q: deque = deque()
        self.snapshot: dict = {}
        self.t = 0.0
        self.deferred: list[str] = []

    def before_cycle(self, eng, t):
        while self.q:
            kind, a, b = self.q.popleft()
            if kind == "put":
                eng.put(a, b)
                self.deferred.append(f"console: put {a} {b:g}")
            elif kind == "key":
                eng.keystroke(a)
                self.deferred.append(f"console: keystroke {a}")
            elif kind == "abort":
                from .slocum.engine import MS_ABORT_USER_INTERRUPT
                eng.abort(MS_ABORT_USER_INTERRUPT, "console abort")

    def after_cycle(self, eng, t):
        self.t = t
        for text in self.deferred:          # the engine's step() started a new event list
            eng.event(text)
        self.deferred.clear()
        self.snapshot = eng.s            # replaced by the engine copy of the next update
        if self.c.reported:
            vals = "  ".join(f"{n}({eng.s.get(n, float('nan')):.6g})" for n in self.c.reported)
            self.c.emit(f"{t:9.0f} s  {vals}")


class Console:
    """Console of one Slocum vehicle in ``mission_handles`` simulated by ``simulator``.
    ``emit``: where report lines and messages go (default: collected in ``self.lines``)."""

    def __init__(self, simulator, mission_handles, vehicle_name: str | None = None, *,
                 emit: Callable[[str], None] | None = None, end_time: float | None = None):
        self.sim = simulator
        self.mh = mission_handles
        names = [n for n, h in mission_handles.vehicles.items() if h.kind == "slocum"]
        if vehicle_name is None:
            if not names:
                raise ValueError("no vehicle flies a Slocum mission")
            vehicle_name = names[0]
        self.name = vehicle_name
        self.h = mission_handles.vehicles[vehicle_name]
        self.ctrl = self.h.controller
        self.lines: list[str] = []
        self.emit = emit or self.lines.append
        self.reported: list[str] = []
        self.end_time = end_time
        self._hook = _Inputs(self)
        self.ctrl.add_cycle_hook(self._hook)
        self._actions: "queue.Queue" = queue.Queue()
        self._running = threading.Event()
        self._stop = threading.Event()
        self._lock = threading.Lock()
        self._orig_current = None
        self._runner = None
        self.error: str | None = None       # why the last run stopped early, if it did
        self._pace = None                   # (sim s, wall s) at the start of the current run
        self.rate: float | None = None      # simulated over wall time of the last run
        self._sequence: deque = deque()     # missions still to start (``sequence``)
        self._loaded: dict[str, float] = {}  # sensors set by ``loadmission``

    # ---------------------------------------------------------------- engine access
    def _ctx(self):
        return self.ctrl.GetMyContextFromRoot(self.sim.get_context())

    def engine(self):
        return self.ctrl.engine(self._ctx())

    @property
    def time(self) -> float:
        return self.sim.get_context().get_time()

    def get(self, name: str) -> float:
        name = name.lower()
        s = self._hook.snapshot if self._running.is_set() else self.engine().s
        if name not in s:
            raise KeyError(f"no sensor {name}")
        return float(s[name])

    def put(self, name: str, value: float) -> None:
        self._hook.q.append(("put", name.lower(), float(value)))

    def key(self, key: str) -> None:
        k = key.upper().replace("CTRL-", "^")
        if k not in KEYS:
            raise ValueError(f"unknown keystroke {key!r} (one of {' '.join(KEYS)})")
        self._hook.q.append(("key", k, None))

    def abort(self) -> None:
        self._hook.q.append(("abort", None, None))

    def report(self, *names: str, add: bool = True) -> list[str]:
        for n in names:
            n = n.lower()
            if add and n not in self.reported:
                self.reported.append(n)
            elif not add and n in self.reported:
                self.reported.remove(n)
        return list(self.reported)

    # ---------------------------------------------------------------- current on the fly
    def set_current(self, speed_m_s: float | None, toward_deg: float = 0.0, *,
                    add: bool = False, ramp_s: float = 60.0) -> None:
        """Uniform current of ``speed_m_s`` flowing toward ``toward_deg`` (true, clockwise
        from north), replacing (or with ``add`` adding to) the scenario's; None restores it.
        The change ramps in linearly over ``ramp_s`` of simulated time."""
        if speed_m_s is None:
            v = None
        else:
            a = math.radians(toward_deg)
            v = (speed_m_s * math.cos(a), speed_m_s * math.sin(a), 0.0)
        self._do(lambda: self._apply_current(v, add, ramp_s))

    def _apply_current(self, v, add, ramp_s):
        sysm = self.h.environment.current_system
        t = self.time
        if hasattr(sysm, "source"):                    # OceanCurrent (a current field)
            if self._orig_current is None:
                self._orig_current = sysm.source
            orig = self._orig_current
            new = orig if v is None else (_Added(orig, v) if add else _Uniform(v))
            sysm.source = _Ramp(sysm.source, new, t, ramp_s) if ramp_s > 0 else new
        else:                                          # ConstantVectorSource: a step
            ctx = sysm.GetMyContextFromRoot(self.sim.get_mutable_context())
            val = sysm.get_mutable_source_value(ctx)
            if self._orig_current is None:
                self._orig_current = np.array(val.get_value())
            new = self._orig_current if v is None else \
                (self._orig_current + np.asarray(v) if add else np.asarray(v))
            val.SetFromVector(new)
        self.emit("current: " + ("scenario's" if v is None else
                                 f"{'+' if add else ''}{math.hypot(v[0], v[1]):.3f} m/s toward "
                                 f"{math.degrees(math.atan2(v[1], v[0])) % 360:.0f} deg")
                  + (f" (ramped over {ramp_s:g} s)" if ramp_s > 0 and
                     hasattr(sysm, "source") else ""))

    def _do(self, fn):
        """Run ``fn`` now, or in the simulation thread if it is advancing."""
        if self._running.is_set() and threading.current_thread() is not self._runner:
            self._actions.put(fn)
        else:
            fn()

    # ---------------------------------------------------------------- running
    def run(self, duration: float | None = None) -> float:
        """Advance ``duration`` s (default: to ``end_time``) in one-cycle chunks, applying
        queued commands between chunks; returns the simulation time reached. ``stop()``
        (from another thread) or the end of the mission ends it early."""
        t = self.time
        t_end = t + duration if duration is not None else self.end_time
        if t_end is None:
            raise ValueError("run() needs a duration or the console's end_time")
        chunk = self.ctrl.cycle_time
        self._stop.clear()
        self._runner = threading.current_thread()
        self._running.set()
        self._pace = (t, time.perf_counter())
        try:
            while self.time < t_end - 1e-9 and not self._stop.is_set():
                self._drain()
                self.sim.AdvanceTo(min(self.time + chunk, t_end))
                self._measure_rate()
                if not self.engine().running:
                    self.emit(f"mission ended: status {self.engine().result}")
                    if not self._start_next_in_sequence():
                        break
        except (RuntimeError, InputError) as e:
            # The simulation cannot go on (the plant's Euler singularity, a current model
            # left behind): said on the console, which stays up for reports and logs.
            self.error = stop_reason(e)
            self.emit(f"run stopped at t = {self.time:.0f} s: {self.error}")
        finally:
            self._running.clear()
            self._drain()
        return self.time

    def _measure_rate(self):
        t0, w0 = self._pace
        wall = time.perf_counter() - w0
        if wall > 0 and self.time > t0:
            self.rate = (self.time - t0) / wall

    def progress(self) -> str:
        """Simulated time of the run's end, the realtime factor and an ETA: on request (the
        ``status`` command), not as a line redrawn under what the user types."""
        from .progress import _clock
        rate = f", {self.rate:,.1f}x real time" if self.rate else ""
        if not self.end_time:
            return f"{self.time:.0f} s simulated{rate}"
        left = max(0.0, self.end_time - self.time)
        eta = f", ETA {_clock(left / self.rate)}" if self.rate and self._running.is_set() \
            else ""
        return (f"{self.time:.0f} s of {self.end_time:.0f} s simulated "
                f"({100.0 * self.time / self.end_time:.1f} %){rate}{eta}")

    def _drain(self):
        while True:
            try:
                fn = self._actions.get_nowait()
            except queue.Empty:
                return
            fn()

    def stop(self) -> None:
        self._stop.set()

    @property
    def running(self) -> bool:
        return self._running.is_set()

    def status(self) -> str:
        s = self._hook.snapshot if self._running.is_set() else self.engine().s
        eng_status = "?" if not s else ("in dialog" if s.get("x_in_surface_dialog") else
                                        f"x_mission_status {s.get('x_mission_status', 0):g}")
        return (f"t = {self.time:.0f} s  {self.name}: {eng_status}, "
                f"m_depth {s.get('m_depth', float('nan')):.2f} m, "
                f"m_altitude {s.get('m_altitude', float('nan')):.2f} m; {self.progress()}")

    # ---------------------------------------------------------------- missions (GliderDOS)
    def _mission_path(self, name: str) -> Path:
        """A mission file as GliderDOS finds it: as given, else in the running card's
        missions/ folder, case-insensitively (spec 2)."""
        from .slocum.mission import _find_case_insensitive
        p = Path(name)
        if p.is_file():
            return p
        folder = Path(self.engine().mission.path).parent
        found = _find_case_insensitive(folder, name)
        if found is None:
            raise ValueError(f"no mission file {name} (looked in {folder})")
        return found

    def _parse(self, name: str):
        """Parse a mission file under the running mission's profile and masterdata; the first
        error is raised as one line."""
        from .slocum.mission import load_mission
        cur = self.engine().mission
        return load_mission(self._mission_path(name), profile=cur.profile.name,
                            masterdata=cur.masterdata)

    def loadmission(self, name: str) -> str:
        """GliderDOS ``loadmission FILE``: apply the file's sensor lines (a sensor-only file
        such as sci_on.mi or setpitch.mi; a mission's behaviors are not started). The values
        hold for the running mission from its next cycle and for every mission started
        here later, under that mission's own sensor lines (spec 4.2)."""
        m = self._parse(name)
        values = {k: av.value for k, av in m.sensors.items()}
        self._loaded.update(values)
        running = self.engine().running
        if running:
            for k, v in values.items():
                self.put(k, v)
        return (f"loadmission {Path(m.path).name}: {len(values)} sensor(s)"
                + (" (next cycle)" if running else " (for the next mission)")
                + ("" if m.is_loadmission else
                   f"; its {len(m.behaviors)} behaviors are not started (use run)"))

    def start_missions(self, *names: str) -> str:
        """GliderDOS ``run FILE`` (one name) or ``sequence FILE...``: once the running
        mission has ended, start the first; each next one starts when the last ends."""
        if not names:
            raise ValueError("give a mission file")
        if self.engine().running:
            raise ValueError("a mission is running: end it first (^C at a dialog, or abort)")
        missions = [self._parse(n) for n in names]      # every file checked before any runs
        for m in missions:
            m.require_behaviors()                       # an InputError is a ValueError
        self._sequence = deque(missions)
        self._start_next_in_sequence()
        return "started " + " then ".join(Path(m.path).name for m in missions)

    def _start_next_in_sequence(self) -> bool:
        if not self._sequence:
            return False
        m = self._sequence.popleft()

        def start():
            ctx = self.ctrl.GetMyMutableContextFromRoot(self.sim.get_mutable_context())
            eng = self.ctrl.start_mission(ctx, m)
            for k, v in self._loaded.items():
                if k not in m.sensors:      # the mission's own sensor lines win
                    eng.s[k] = v
            self.emit(f"mission {Path(m.path).name} started")
        self._do(start)
        return True

    # ---------------------------------------------------------------- text commands
    def execute(self, line: str, *, run_async: Callable | None = None) -> str:
        """One GliderDOS-like command line -> its reply text ('' if none). ``run`` blocks
        unless ``run_async(duration)`` is given (the terminal starts a thread)."""
        try:
            tok = shlex.split(line)
        except ValueError as e:
            return f"? {e}"
        if not tok:
            return ""
        cmd = tok[0].lower()
        args = tok[1:]
        try:
            if cmd in ("help", "?"):
                return HELP
            if cmd.upper().replace("CTRL-", "^") in KEYS:
                self.key(cmd)
                return f"{cmd.upper()} queued"
            if cmd == "get" and len(args) == 1:
                return f"sensor: {args[0].lower()} = {self.get(args[0]):.10g}"
            if cmd == "put" and len(args) == 2:
                self.put(args[0], float(args[1]))
                return f"{args[0].lower()} = {float(args[1]):g} (next cycle)"
            if cmd == "report":
                if args and args[0] == "++":
                    return "reporting: " + " ".join(self.report(*args[1:]))
                if args and args[0] == "--":
                    return "reporting: " + " ".join(self.report(*args[1:], add=False))
                if args == ["clearall"]:
                    self.reported.clear()
                    return "reports cleared"
                if args in (["list"], []):
                    return "reporting: " + (" ".join(self.reported) or "nothing")
                if args:
                    return "reporting: " + " ".join(self.report(*args))
            if cmd == "abort" and not args:
                self.abort()
                return "abort queued"
            if cmd == "current":
                if args == ["off"]:
                    self.set_current(None)
                    return "current: back to the scenario's"
                add = bool(args) and args[0] == "add"
                nums = args[1:] if add else args
                if len(nums) == 2:
                    self.set_current(float(nums[0]), float(nums[1]), add=add)
                    return ""
            if cmd in ("run", "sequence") and args and args[0].lower().endswith(".mi"):
                if cmd == "run" and len(args) > 1:
                    return "? run takes one mission (sequence runs several)"
                reply = self.start_missions(*args)
                if self.end_time is None:
                    return reply
                if run_async is not None:
                    run_async(None)
                    return reply + "; running"
                return f"{reply}; t = {self.run(None):.0f} s"
            if cmd == "loadmission" and len(args) == 1:
                return self.loadmission(args[0])
            if cmd == "run" and len(args) <= 1:
                dur = float(args[0]) if args else None
                if run_async is not None:
                    run_async(dur)
                    return "running"
                return f"t = {self.run(dur):.0f} s"
            if cmd == "stop" and not args:
                self.stop()
                return "stopping"
            if cmd == "status" and not args:
                return self.status()
        except (KeyError, ValueError) as e:
            return f"? {e}"
        return f"? unknown command or arguments: {line.strip()} (help lists them)"
