"""The backseat-driver endpoint: the simulated glider's extctl UART over a pty or TCP.

A backseat program written for the real glider opens ``endpoint.device`` (a pseudo-terminal
slave, optionally behind a stable symlink) exactly as it would open ``/dev/ttyS1``, or connects
to ``127.0.0.1:<port>``. The protocol logic is ``augdrake.slocum.extctl.ExtctlSession``; this
module moves its bytes and couples the two clocks:

- **lockstep** (default): after each control cycle's ``$SD`` burst the simulator waits (wall
  clock, at most ``timeout_s``) for the backseat's answer: at least one complete line, and then
  ``quiet_s`` without further bytes. Everything in that answer is applied at the next cycle, so
  a backseat that answers each ``$SD`` burst in one write gives the same run at any speed.
  A backseat that stays silent for ``max_missed`` cycles in a row is no longer waited for (the
  simulation free-runs and logs it) until it speaks again.
- **free-running**: no waiting; whatever arrived since the last cycle is applied at the next
  one. Combine with ``Simulator.set_target_realtime_rate(factor)`` (``attach_backseat(...,
  realtime_factor=10)``) for interactive use at 1x, 10x, ...

Garbage (bad checksums, truncated lines, unknown sentences, binary noise) is answered ``$ER``
and logged; a client that disconnects is waited for (lockstep) or ignored (free-running) and
gets a full ``$SD`` when it comes back. ``$HI`` is the proglet starting: once per link-up (the
first client connected after it sees it), not at every open of the pty or TCP connection, as
on the glider's UART, which cannot tell who is listening. Nothing the backseat does stops the
simulation. The endpoint hooks into ``SlocumController.add_cycle_hook``; no Drake here.
"""

from __future__ import annotations

import errno
import logging
import os
import select
import socket
import time
from dataclasses import dataclass, field
from pathlib import Path

from .errors import InputError
from .slocum.extctl import (ExtctlIni, ExtctlSession, ModeBits, Write, find_extctl_ini,
                            find_proglets_dat, load_extctl_ini, proglet_start_sensor)
from .slocum.sane import check_value, check_write

log = logging.getLogger("augdrake.backseat")


# ------------------------------------------------------------------------------ transports

class PtyTransport:
    """A pseudo-terminal: we hold the master, the backseat opens ``device`` (raw, 8N1).

    Linux reports "no slave open" as EIO on the master; that is how (dis)connection is seen.
    Nothing is written while nobody is connected (the tty would hand stale bytes to the next
    opener)."""

    kind = "pty"

    def __init__(self, link: str | Path | None = None):
        import tty
        self.master, slave = os.openpty()
        tty.setraw(slave)
        self.device = os.ttyname(slave)
        os.close(slave)
        os.set_blocking(self.master, False)
        self.link = None
        if link is not None:
            self.link = Path(link)
            if self.link.is_symlink():
                self.link.unlink()            # a stale link from an earlier run
            elif self.link.exists():
                os.close(self.master)
                raise InputError(f"{self.link} exists and is not a symlink", field="link")
            self.link.symlink_to(self.device)
        self.connected = False
        self._stash = b""              # bytes read while probing the connection

    @property
    def address(self) -> str:
        return str(self.link or self.device)

    def poll(self) -> bool:
        """Update and return ``connected`` (cheap: one non-blocking read attempt)."""
        data = self._read()
        if data:
            self._stash += data
        return self.connected

    def _read(self) -> bytes:
        try:
            data = os.read(self.master, 4096)
        except BlockingIOError:
            self.connected = True
            return b""
        except OSError as e:
            if e.errno == errno.EIO:
                self.connected = False
                return b""
            raise
        self.connected = True
        return data

    def read(self) -> bytes:
        out = bytearray(self._stash)
        self._stash = b""
        while True:
            data = self._read()
            if not data:
                return bytes(out)
            out += data

    def wait_readable(self, timeout: float) -> bool:
        """Block until bytes may be read or ``timeout``; while nobody is connected the master
        is always 'readable' (EIO), so poll for a connection instead."""
        if self._stash:
            return True
        if not self.connected:
            end = time.monotonic() + timeout
            while not self.poll():
                left = end - time.monotonic()
                if left <= 0:
                    return False
                time.sleep(min(0.005, left))
            if self._stash:
                return True
            timeout = max(0.0, end - time.monotonic())
        r, _, _ = select.select([self.master], [], [], timeout)
        return bool(r)

    def write(self, data: bytes) -> None:
        if not self.connected or not data:
            return
        try:
            os.write(self.master, data)
        except BlockingIOError:
            log.warning("pty output buffer full: %d bytes dropped", len(data))
        except OSError as e:
            if e.errno != errno.EIO:
                raise
            self.connected = False

    def close(self) -> None:
        if self.master is not None:
            os.close(self.master)
            self.master = None
        if self.link is not None and self.link.is_symlink():
            self.link.unlink()


class TcpTransport:
    """A listening socket on localhost; one backseat at a time (a new client replaces the
    old one, as when a cable is moved)."""

    kind = "tcp"

    def __init__(self, port: int = 0, host: str = "127.0.0.1"):
        self.server = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        self.server.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            self.server.bind((host, port))
        except OSError as e:
            self.server.close()
            raise InputError(f"cannot listen on {host}:{port}: {e.strerror}",
                             field="backseat") from None
        self.server.listen(1)
        self.server.setblocking(False)
        self.host, self.port = self.server.getsockname()
        self.client: socket.socket | None = None
        self.new_connection = False

    @property
    def address(self) -> str:
        return f"{self.host}:{self.port}"

    @property
    def connected(self) -> bool:
        return self.client is not None

    def _accept(self) -> None:
        try:
            c, _ = self.server.accept()
        except BlockingIOError:
            return
        if self.client is not None:
            self.client.close()
        c.setblocking(False)
        c.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        self.client = c
        self.new_connection = True

    def poll(self) -> bool:
        self._accept()
        return self.connected

    def read(self) -> bytes:
        self._accept()
        out = bytearray()
        while self.client is not None:
            try:
                data = self.client.recv(4096)
            except BlockingIOError:
                break
            except OSError:
                data = b""
            if not data:
                self.client.close()
                self.client = None
                break
            out += data
        return bytes(out)

    def wait_readable(self, timeout: float) -> bool:
        socks = [self.server] + ([self.client] if self.client is not None else [])
        r, _, _ = select.select(socks, [], [], timeout)
        if self.server in r:
            self._accept()
        return bool(r)

    def write(self, data: bytes) -> None:
        if self.client is None or not data:
            return
        try:
            self.client.sendall(data)
        except OSError:
            self.client.close()
            self.client = None

    def close(self) -> None:
        if self.client is not None:
            self.client.close()
            self.client = None
        self.server.close()


# ------------------------------------------------------------------------------ the endpoint

@dataclass
class BackseatStats:
    cycles: int = 0
    waits: int = 0
    wait_s: float = 0.0            # wall time spent waiting for the backseat
    timeouts: int = 0
    connects: int = 0
    disconnects: int = 0
    bytes_in: int = 0
    bytes_out: int = 0
    writes_applied: int = 0
    events: list = field(default_factory=list)     # (sim time, level, text)


class BackseatEndpoint:
    """One glider's extctl link. Use ``attach_backseat``; or build it yourself and pass it to
    ``SlocumController.add_cycle_hook``.

    ``start_sensor``: the extctl proglet's start sensor (``proglets.dat``); the link is up
    while it is >= 0 (spec 17.1) or while ``c_science_all_on`` is (``_proglet_running``),
    unless ``always_on``. ``connect_timeout_s``: in lockstep, how long the first cycle waits
    for the backseat to open the link."""

    def __init__(self, ini: ExtctlIni, transport, *, profile: str = "bsd", card_root=None,
                 write_root=None, lockstep: bool = True, timeout_s: float = 2.0,
                 connect_timeout_s: float = 10.0, quiet_s: float = 0.001, max_missed: int = 3,
                 start_sensor: str = "c_extctl_on", always_on: bool = False,
                 full_refresh_s: float = 0.0, log_file=None):
        self.ini = ini
        self.transport = transport
        self.lockstep = lockstep
        self.timeout_s = float(timeout_s)
        self.connect_timeout_s = float(connect_timeout_s)
        self.quiet_s = float(quiet_s)
        self.max_missed = int(max_missed)
        self.start_sensor = start_sensor
        self.always_on = always_on
        self.full_refresh_s = float(full_refresh_s)
        self.profile = profile
        self.stats = BackseatStats()
        self._t = 0.0
        self._eng = None
        self._log_file = open(log_file, "a") if log_file is not None else None
        self.session = ExtctlSession(ini, profile=profile, card_root=card_root,
                                     write_root=write_root, on_log=self._log,
                                     check=self._check_write)
        self.link_up = False
        self._hi_sent = False           # this link-up's $HI reached a client
        self._was_connected = False
        self._missed = 0
        self._ever_connected = False
        self._t_full = -1e18
        self._closed = False
        self._before = False
        self._deferred: list[str] = []

    @property
    def address(self) -> str:
        return self.transport.address

    @property
    def device(self) -> str:
        return self.transport.address

    # logging: Python logging, the stats list, the engine's mission log, an optional file
    def _log(self, level: str, text: str) -> None:
        getattr(log, level)("[%s t=%.0f] %s", self.address, self._t, text)
        self.stats.events.append((self._t, level, text))
        if self._eng is not None and level != "debug":
            # the engine's step() starts a fresh event list: hold events from before it
            if self._before:
                self._deferred.append(text)
            else:
                self._eng.event(f"extctl: {text}")
        if self._log_file is not None:
            self._log_file.write(f"{self._t:10.1f} {level:7s} {text}\n")

    def _check_write(self, name: str, value: float) -> str | None:
        """A ``$SW`` value the running mission cannot fly is refused (``$ER``), not applied:
        the backseat is another computer, and no sentence of it may stop the glider."""
        e = self.ini.by_name.get(name)
        unit = e.units.lower() if e is not None else "X"
        if self._eng is None:            # no mission yet (bytes arrive only in cycle hooks)
            return check_value(value, unit)
        return check_write(self._eng.mission, name, value, self._eng.s, unit)

    # ---------------------------------------------------------------- cycle hooks
    def before_cycle(self, eng, t: float) -> None:
        """Apply what the backseat sent since the last cycle (engine step 3)."""
        self._t, self._eng = t, eng
        if not self.link_up:
            return
        self._before = True
        try:
            self._pump()                          # free-running: whatever arrived meanwhile
        finally:
            self._before = False
        self.stats.writes_applied += apply_pending(eng, self.session.take_pending(),
                                                   self.profile)

    def after_cycle(self, eng, t: float) -> None:
        """Send this cycle's ``$SD`` and (lockstep) wait for the backseat's answer."""
        self._t, self._eng = t, eng
        self.stats.cycles += 1
        for text in self._deferred:
            eng.event(f"extctl: {text}")
        self._deferred.clear()
        s = eng.s
        want_up = self.always_on or self._proglet_running(s)
        if not eng.running:
            want_up = False
        if want_up != self.link_up:
            self.link_up = want_up
            if want_up:
                if self.lockstep and not self._ever_connected:
                    self._wait_connection(self.connect_timeout_s)
                self.transport.poll()
                if getattr(self.transport, "new_connection", False):
                    self.transport.new_connection = False     # greeted just below
                self._was_connected = self.transport.connected
                self._hi_sent = False
                if self._was_connected:
                    self._ever_connected = True
                    self.stats.connects += 1
                    self._greet(s)
                else:
                    self._log("info", "link up: nobody listening yet ($HI when a backseat "
                                      "connects)")
                self._t_full = t
            else:
                self.session.bye()
                self._flush()
                return
        if not self.link_up:
            # the proglet is not running: what the backseat sends now is lost, as on the glider
            dropped = self.transport.read() if self.transport.poll() else b""
            if dropped:
                self._log("debug", f"link down: {len(dropped)} bytes dropped")
            return
        self._check_connection(s)
        full = self.full_refresh_s > 0 and t - self._t_full >= self.full_refresh_s
        if full:
            self._t_full = t
        self.session.tick()
        n = self.session.sd(s, full=full)
        if n == 0 and self.lockstep:
            self.session.sd(s, full=True)        # every lockstep cycle gets an $SD to answer
        self._flush()
        if self.lockstep:
            self._await_answer(s)

    def _proglet_running(self, s) -> bool:
        """The science computer runs extctl while its start sensor is >= 0, or while
        ``c_science_all_on`` is >= 0 and ``c_science_all_on_enabled`` is non-zero: that value
        is "set into the C_xxx_ON for all installed sensors on the science computer"
        (masterdata), which is how backseat cards start it (sci_on.mi, sample sensor_type 0;
        spec 8.2: under twr-10.5 extctl is started by c_science_all_on). Project rule: either
        one starts it; the science-all value does not switch off a started proglet."""
        if s.get(self.start_sensor, -1.0) >= 0:
            return True
        return s.get("c_science_all_on_enabled", 1.0) != 0 and \
            s.get("c_science_all_on", -1.0) >= 0

    # ---------------------------------------------------------------- I/O
    def _flush(self) -> None:
        data = self.session.take_output()
        if data and self.transport.connected:
            self.transport.write(data)
            self.stats.bytes_out += len(data)

    def _check_connection(self, s) -> None:
        self.transport.poll()
        new = getattr(self.transport, "new_connection", False)
        if new:
            self.transport.new_connection = False
        con = self.transport.connected
        if con and (not self._was_connected or new):
            if self._ever_connected:
                self._log("info", f"backseat reconnected on {self.address}")
            self._ever_connected = True
            self.stats.connects += 1
            self._was_connected = True
            self._greet(s)
        elif not con and self._was_connected:
            self._was_connected = False
            self.stats.disconnects += 1
            self.session.decoder.reset()
            self.session.take_output()
            self._log("warning", f"backseat disconnected from {self.address}")

    def _greet(self, s) -> None:
        """A client on the line: ``$HI`` and every ``is`` value if this link-up's ``$HI`` has
        not reached anyone yet, otherwise every ``is`` value only (a client that opens the
        device once per run must not see a new ``$HI`` each time: that is the proglet
        restarting, spec 17.4)."""
        if self._hi_sent:
            self.session.resync(s)
        else:
            self.session.hello(s)
            self._hi_sent = True

    def _pump(self) -> int:
        """Read whatever is there, process it, send the immediate replies; lines seen."""
        data = self.transport.read()
        if not data:
            return 0
        self.stats.bytes_in += len(data)
        n = self.session.feed(data)
        self._flush()
        return n

    def _wait_connection(self, timeout: float) -> None:
        end = time.monotonic() + timeout
        while not self.transport.poll():
            left = end - time.monotonic()
            if left <= 0:
                self._log("warning", f"no backseat on {self.address} after {timeout:g} s")
                return
            self.transport.wait_readable(min(0.05, left))

    def _await_answer(self, s) -> None:
        if self._missed >= self.max_missed:
            # a silent backseat is no longer waited for; anything it sends revives lockstep
            if self._pump() > 0:
                self._missed = 0
            return
        t0 = time.monotonic()
        end = t0 + self.timeout_s
        lines = 0
        if not self.transport.connected:
            # gone: give it until the timeout to come back, then greet it as on the glider
            while not self.transport.poll() and time.monotonic() < end:
                self.transport.wait_readable(min(0.01, max(0.0, end - time.monotonic())))
            self._check_connection(s)
            self._flush()
        while self.transport.connected:
            left = end - time.monotonic()
            if left <= 0:
                break
            ready = self.transport.wait_readable(min(self.quiet_s, left) if lines else left)
            if getattr(self.transport, "new_connection", False):
                self._check_connection(s)         # a new TCP client: greet it right away
                self._flush()
                continue
            if not ready:
                if lines and not self.session.busy:
                    break                         # answer complete: the line went quiet
                continue
            lines += self._pump()
        self.stats.waits += 1
        self.stats.wait_s += time.monotonic() - t0
        if lines == 0:
            self.stats.timeouts += 1
            self._missed += 1
            self._log("warning" if self._missed >= self.max_missed else "debug",
                      f"no answer from the backseat within {self.timeout_s:g} s"
                      + (f" ({self._missed} cycles): lockstep suspended until it speaks again"
                         if self._missed >= self.max_missed else ""))
        else:
            self._missed = 0

    def close(self) -> None:
        if self._closed:
            return
        self._closed = True
        if self.link_up:
            self.session.bye()
            self._flush()
            if self.transport.connected:
                time.sleep(0.1)               # let the backseat read $BY before the hangup
        self.transport.close()
        if self._log_file is not None:
            self._log_file.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def apply_pending(eng, items, profile: str) -> int:
    """Queue a session's ``$SW`` writes and ``$MD`` mode bits on the engine for its next
    cycle (step 3); returns how many. Mode bits build on a ``u_mission_mode`` written in the
    same batch, else on the engine's (0 under the bsd dead-man clear, spec 18)."""
    s = eng.s
    mode = None
    for w in items:
        if isinstance(w, Write):
            eng.put(w.name, w.value)
            if w.name == "u_mission_mode":
                mode = int(w.value)
        elif isinstance(w, ModeBits):
            if mode is None:
                clear = profile == "bsd" and s.get("u_mission_mode_clear", 0) != 0
                mode = 0 if clear else int(s.get("u_mission_mode", 0))
            mode = w.apply(mode)
            eng.put("u_mission_mode", float(mode))
    return len(items)


def make_transport(transport: str = "pty", *, port: int = 0, link=None):
    """``"pty"`` or ``"tcp"`` / ``"tcp:PORT"``."""
    if transport == "pty":
        return PtyTransport(link)
    if transport.startswith("tcp"):
        _, _, p = transport.partition(":")
        try:
            return TcpTransport(int(p) if p else port)
        except ValueError:
            raise InputError(f"bad TCP port in {transport!r}", field="backseat") from None
    raise InputError(f"unknown backseat transport {transport!r} (pty, tcp or tcp:PORT)",
                     field="backseat")


def card_root_of(mission) -> Path:
    """The flight card holding a mission (the folder above ``missions/``)."""
    p = Path(mission.path).resolve().parent
    return p.parent if p.name.lower() == "missions" else p


def attach_backseat(simulator, mission_handles, vehicle_name: str, transport: str = "pty", *,
                    lockstep: bool = True, timeout_s: float = 2.0,
                    connect_timeout_s: float = 10.0, realtime_factor: float | None = None,
                    extctl_ini=None, link=None, always_on: bool = False,
                    **options) -> BackseatEndpoint:
    """Give ``vehicle_name``'s SlocumController an extctl link; returns the endpoint (its
    ``address`` is the device path or host:port to hand to the backseat; ``close()`` it
    after the run).

    ``extctl_ini``: this file, else the scenario's ``mission.slocum.extctl_ini``, else the
    flight card's (``science/config/extctl.ini`` inside it, or in ``science/`` beside
    ``flight/`` as on the glider's cards). The proglet's start sensor comes from the card's
    ``proglets.dat`` when there is one (else ``c_extctl_on``). Files the backseat requests
    are served from the flight card, files it writes go to the vehicle's log folder
    (``<log_dir>/science/<dir>``). ``realtime_factor``: pace the simulator at that multiple
    of wall time (free-running use); None leaves the simulator alone."""
    h = mission_handles.vehicles[vehicle_name]
    ctrl = h.controller
    if not hasattr(ctrl, "add_cycle_hook"):
        raise InputError(f"vehicle {vehicle_name} does not fly a Slocum mission",
                         field="backseat")
    mission = ctrl.engine(ctrl.GetMyContextFromRoot(simulator.get_context())).mission
    sl = h.entry.mission.slocum
    profile = sl.profile
    root = card_root_of(mission)
    if extctl_ini is None:
        extctl_ini = getattr(sl, "extctl_ini", None)
    ini_path = Path(extctl_ini) if extctl_ini is not None else find_extctl_ini(root)
    if ini_path is None:
        raise InputError(f"no extctl.ini in the flight card {root} (science/config/, or "
                         f"science/config/ beside it): give --extctl-ini", field="backseat")
    if not ini_path.is_file():
        raise InputError("extctl.ini not found", file=str(ini_path), field="extctl_ini")
    ini = load_extctl_ini(ini_path, profile=profile)
    if "start_sensor" not in options:
        dat = find_proglets_dat(root)
        options["start_sensor"] = proglet_start_sensor(dat) if dat is not None \
            else "c_extctl_on"
    write_root = Path(h.log_dir) / "science" if h.log_dir is not None else None
    ep = BackseatEndpoint(ini, make_transport(transport, link=link), profile=profile,
                          card_root=root, write_root=write_root, lockstep=lockstep,
                          timeout_s=timeout_s, connect_timeout_s=connect_timeout_s,
                          always_on=always_on,
                          log_file=(Path(h.log_dir) / "extctl.log") if h.log_dir else None,
                          **options)
    ctrl.add_cycle_hook(ep)
    if realtime_factor is not None:
        simulator.set_target_realtime_rate(float(realtime_factor))
    log.info("%s: extctl on %s (%s)", vehicle_name, ep.address,
             "lockstep" if lockstep else "free-running")
    return ep
