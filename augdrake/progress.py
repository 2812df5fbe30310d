"""A one-line progress report on a terminal, rewritten in place (``\\r``) at most twice a
second of wall time: simulated time, realtime factor and ETA for a run, runs done for a batch.

It only reads the clock and the time it is given, so a run shows the same bits with and
without it (it is driven from the Simulator's monitor, which reads the context; chunked
``AdvanceTo`` calls would change the error-controlled integrator's step sequence). Quiet when
the stream is not a terminal (a log file, a pipe, CI) unless forced on.
"""

from __future__ import annotations

import sys
import time


def _clock(seconds: float) -> str:
    """``1 h 02 min``, ``3 min 05 s``, ``12 s``: durations a reader takes in at a glance."""
    if seconds != seconds or seconds == float("inf"):
        return "?"
    s = int(round(seconds))
    if s >= 3600:
        return f"{s // 3600} h {s % 3600 // 60:02d} min"
    if s >= 60:
        return f"{s // 60} min {s % 60:02d} s"
    return f"{s} s"


def stream_wants_progress(stream=None, quiet: bool = False) -> bool:
    """Progress on ``stream`` (default stderr): when it is a terminal and not ``quiet``."""
    stream = sys.stderr if stream is None else stream
    if quiet:
        return False
    try:
        return bool(stream.isatty())
    except (AttributeError, ValueError):    # a closed or file-less stream
        return False


class Progress:
    """``update(done)`` from a loop, ``close()`` at the end. ``total``: the amount at which
    the job is done (simulated seconds, runs); ``describe(done, total, rate, eta_s, wall_s)`` makes
    the line (default: simulated time, realtime factor, ETA; ``wall_s`` since the start). ``enabled=None``: only on a
    terminal. ``clock``: wall time in seconds (``time.perf_counter``; a loop that starts
    later sets ``t0`` from it)."""

    def __init__(self, total: float, enabled: bool | None = None, *, stream=None,
                 interval_s: float = 0.5, describe=None, start: float = 0.0,
                 clock=time.perf_counter):
        self.stream = sys.stderr if stream is None else stream
        self.enabled = stream_wants_progress(self.stream) if enabled is None else bool(enabled)
        self.total = float(total)
        self.interval = interval_s
        self.describe = describe or sim_time_line
        self.start = float(start)
        self.clock = clock
        self.t0 = clock()
        self._last = -float("inf")
        self._width = 0
        self.done = self.start

    def update(self, done: float, force: bool = False) -> None:
        if not self.enabled:
            return
        now = self.clock()
        if not force and now - self._last < self.interval:
            return
        self._last = now
        self.done = done
        wall = now - self.t0
        rate = (done - self.start) / wall if wall > 0 else float("nan")
        eta = (self.total - done) / rate if rate > 0 else float("nan")
        line = self.describe(done, self.total, rate, eta, wall)
        # pad over a longer previous line: \r only moves the cursor
        pad = max(0, self._width - len(line))
        self._width = len(line)
        self.stream.write("\r" + line + " " * pad)
        self.stream.flush()

    def close(self, done: float | None = None) -> None:
        """The last line, then a newline, so what is printed next starts clean."""
        if not self.enabled:
            return
        self.update(self.done if done is None else done, force=True)
        self.stream.write("\n")
        self.stream.flush()
        self.enabled = False


def sim_time_line(t: float, total: float, rate: float, eta_s: float, wall_s: float) -> str:
    frac = min(1.0, t / total) if total > 0 else 1.0
    bar = "#" * int(20 * frac)
    return (f"[{bar:<20}] {t / 3600:.2f} h of {total / 3600:.2f} h simulated  "
            f"{f'{rate:,.0f}' if rate > 0 else '?'}x real time  ETA {_clock(eta_s)}")


def runs_line(skipped: int, failed=lambda: 0):
    """A batch's line: runs done of the total (``skipped``: finished by an earlier call;
    ``failed()``: how many of the done failed), wall time so far and ETA."""
    def describe(done: float, total: float, rate: float, eta_s: float, wall_s: float) -> str:
        frac = done / total if total > 0 else 1.0
        n_failed = failed()
        return (f"[{'#' * int(20 * frac):<20}] {int(done)}/{int(total)} runs done "
                f"({skipped} finished before{f', {n_failed} failed' if n_failed else ''}), "
                f"{_clock(wall_s)} elapsed, "
                f"ETA {_clock(eta_s) if done > skipped else '?'}")
    return describe


_IMPORTED = time.perf_counter()


def process_age_s() -> float:
    """Wall time since this process started (interpreter start-up and imports included):
    Linux's /proc start time; elsewhere the time since augdrake was first imported."""
    try:
        import os
        with open("/proc/self/stat") as f:
            # field 22 (starttime, clock ticks since boot) comes after the ")" of the command
            start_ticks = int(f.read().rsplit(")", 1)[1].split()[19])
        with open("/proc/uptime") as f:
            uptime = float(f.read().split()[0])
        return max(0.0, uptime - start_ticks / os.sysconf("SC_CLK_TCK"))
    except (OSError, ValueError, IndexError, AttributeError):
        return time.perf_counter() - _IMPORTED
