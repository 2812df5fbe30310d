#!/usr/bin/env python3
"""An example backseat driver (BSD) for a Slocum glider, speaking only the extctl protocol.

Standalone: Python standard library only, no augdrake import. It runs unchanged against a real
glider's science UART (``python backseat_driver.py /dev/ttyS1``) or against augdrake's simulated
one (the pty device or ``tcp:HOST:PORT`` the simulator prints).

Adaptive mission (written for examples/bsd_card/missions/bsd_yo.mi):

- **Dive depth**: on every dive it estimates the water depth from ``m_depth + m_altitude``;
  at the bottom of the dive it sets the next dive's target to
  ``clip(shallowest water depth seen - clearance, min_dive, max_dive)`` (0.5 m steps) by
  writing ``u_mission_param_a`` (the yo's ``d_target_depth`` is 1000000).
- **Next waypoint**: it holds its own waypoint list; when the glider's position
  (``m_lat``/``m_lon``) is within ``radius`` of the current one, it writes the next one into
  ``u_mission_param_c``/``_d`` (the goto_wpt ``wpt_x``/``wpt_y``, lon/lat DDMM).
- Each ``$SD`` burst is answered in one write: changed values, the 16 s re-send of every cached
  value (four pairs per ``$SW``, glider time), and its status word ``sci_generic_a``
  (dives * 100 + waypoints reached) as a heartbeat.

The index map comes from ``--ini`` (the BSD's own copy of extctl.ini) or, without it, is
fetched from the glider with ``$FR,extctl.ini`` / ``$FI`` / ``$GO`` after every ``$HI``, or at
the first ``$SD`` when the driver starts after the proglet did (it never sees that ``$HI``).
Every decision is printed with the glider time, so runs can be compared.
"""

from __future__ import annotations

import argparse
import base64
import math
import os
import select
import socket
import sys
import time


def checksum(body: str) -> int:
    c = 0
    for b in body.encode("ascii"):
        c ^= b
    return c


def sentence(body: str) -> bytes:
    return f"${body}*{checksum(body):02X}\r\n".encode("ascii")


def parse(line: str):
    """'$BODY*HH' -> list of fields, or None when it does not validate."""
    k = line.rfind("$")
    line = line[k:] if k >= 0 else line
    star = line.rfind("*")
    if not line.startswith("$") or star < 0:
        return None
    body = line[1:star]
    try:
        if int(line[star + 1:star + 3], 16) != checksum(body):
            return None
    except (ValueError, UnicodeEncodeError):
        return None
    return body.split(",")


def parse_ini(text: str) -> dict:
    """name -> index, counting on across the mp/os/is sections."""
    index, i, skip = {}, 0, False
    for raw in text.splitlines():
        line = raw.split("#", 1)[0].strip()
        if not line:
            continue
        if skip:
            skip = False
            continue
        tok = line.split()
        if tok[0] in ("baud", "packet_size"):
            skip = len(tok) == 1
            continue
        if tok[0] in ("mp", "os", "is") and len(tok) == 1:
            continue
        index[tok[0].lower()] = i
        i += 1
    return index


def ddmm_to_deg(v: float) -> float:
    s = -1.0 if v < 0 else 1.0
    v = abs(v)
    d = math.floor(v / 100.0)
    return s * (d + (v - 100.0 * d) / 60.0)


def deg_to_ddmm(d: float) -> float:
    s = -1.0 if d < 0 else 1.0
    d = abs(d)
    deg = math.floor(d)
    return s * (deg * 100.0 + (d - deg) * 60.0)


def distance_m(lat1, lon1, lat2, lon2) -> float:
    """Flat-earth distance, good to well under 1 % over a few km."""
    k = math.pi / 180.0 * 6371000.0
    dn = (lat2 - lat1) * k
    de = (lon2 - lon1) * k * math.cos(math.radians(0.5 * (lat1 + lat2)))
    return math.hypot(dn, de)


class Link:
    """The serial device (raw 8N1) or a TCP socket."""

    def __init__(self, target: str):
        if target.startswith("tcp:"):
            host, _, port = target[4:].rpartition(":")
            self.sock = socket.create_connection((host or "127.0.0.1", int(port)), timeout=10)
            self.sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
            self.sock.setblocking(False)
            self.fd = self.sock.fileno()
        else:
            import termios
            import tty
            self.sock = None
            self.fd = os.open(target, os.O_RDWR | os.O_NOCTTY | os.O_NONBLOCK)
            tty.setraw(self.fd)
            attrs = termios.tcgetattr(self.fd)
            attrs[4] = attrs[5] = termios.B9600      # what the glider's UART runs at
            termios.tcsetattr(self.fd, termios.TCSANOW, attrs)

    def read(self, timeout: float) -> bytes | None:
        """Bytes, b'' on timeout, None when the glider side went away."""
        r, _, _ = select.select([self.fd], [], [], timeout)
        if not r:
            return b""
        try:
            data = self.sock.recv(4096) if self.sock else os.read(self.fd, 4096)
        except BlockingIOError:
            return b""
        except OSError:
            return None
        return data or None

    def write(self, data: bytes) -> None:
        view = memoryview(data)
        while view:
            try:
                n = self.sock.send(view) if self.sock else os.write(self.fd, view)
            except BlockingIOError:
                select.select([], [self.fd], [], 1.0)
                continue
            view = view[n:]

    def close(self) -> None:
        if self.sock:
            self.sock.close()
        else:
            os.close(self.fd)


class Driver:
    RESEND_S = 16.0

    def __init__(self, args, index: dict | None):
        self.a = args
        self.index = index
        self.fetching = None               # list of chunks while $FR,extctl.ini runs
        self.values: dict[str, float] = {}
        self.cache: dict[str, float] = {}  # everything we wrote, re-sent every 16 s
        self.t_resend = None
        self.wpts = [tuple(float(x) for x in w.split(",")) for w in args.waypoint]
        self.k = 0
        self.reached = 0
        self.dives = 0
        self.diving = False
        self.prev_depth = None
        self.shallowest = None
        self.dive_target = None

    def log(self, text: str) -> None:
        t = self.values.get("m_present_time")
        stamp = f"{t:.0f}" if t is not None else "-"
        print(f"bsd t={stamp} {text}", flush=True)

    # -- protocol
    def on_hello(self) -> list[bytes]:
        self.log("$HI: glider extctl started")
        self.t_resend = None
        if self.index is None or self.a.ini is None:
            return self.fetch_index()
        return []

    def fetch_index(self) -> list[bytes]:
        self.fetching = []
        return [sentence("FR,extctl.ini")]

    def on_file_chunk(self, fields) -> list[bytes]:
        if self.fetching is None:
            return []
        if len(fields) > 1 and fields[1]:
            self.fetching.append(base64.b64decode(fields[1]))
            return [sentence("GO")]
        self.index = parse_ini(b"".join(self.fetching).decode("ascii", "replace"))
        self.fetching = None
        self.log(f"index map fetched: {len(self.index)} entries")
        return []

    def on_data(self, fields) -> None:
        if self.index is None:
            return
        names = {i: n for n, i in self.index.items()}
        for pair in fields[1:]:
            i, _, v = pair.partition(":")
            try:
                self.values[names[int(i)]] = float(v)
            except (KeyError, ValueError):
                pass

    # -- the adaptive mission: decide once per $SD burst
    def decide(self) -> dict[str, float]:
        v, out = self.values, {}
        depth, alt = v.get("m_depth"), v.get("m_altitude")
        if depth is not None:
            if alt is not None and alt > 0 and depth > 1.0:
                wd = depth + alt
                self.shallowest = wd if self.shallowest is None else min(self.shallowest, wd)
            if self.prev_depth is not None:
                if depth > self.prev_depth + 0.05 and depth > 1.0:
                    self.diving = True
                elif self.diving and depth < self.prev_depth - 0.05:
                    self.diving = False            # bottom of a dive
                    self.dives += 1
                    if self.shallowest is not None:
                        tgt = self.shallowest - self.a.clearance
                        tgt = min(self.a.max_dive, max(self.a.min_dive, round(tgt * 2) / 2))
                        if tgt != self.dive_target:
                            self.dive_target = tgt
                            out["u_mission_param_a"] = tgt
                            self.log(f"dive {self.dives} bottom at {self.prev_depth:.1f} m, "
                                     f"water {self.shallowest:.1f} m: dive depth -> {tgt:g} m")
                    self.shallowest = None
            self.prev_depth = depth
        lat, lon = v.get("m_lat"), v.get("m_lon")
        if self.wpts and lat is not None and lon is not None and abs(lat) < 9000:
            wlat, wlon = self.wpts[self.k]
            d = distance_m(ddmm_to_deg(lat), ddmm_to_deg(lon), wlat, wlon)
            if d < self.a.radius:
                self.reached += 1
                self.k = (self.k + 1) % len(self.wpts)
                self.log(f"waypoint {self.reached} reached ({d:.0f} m): next {self.wpts[self.k]}")
            wlat, wlon = self.wpts[self.k]
            target = {"u_mission_param_c": deg_to_ddmm(wlon), "u_mission_param_d": deg_to_ddmm(wlat)}
            for name, val in target.items():
                if abs(self.cache.get(name, 1e9) - val) > 1e-6:
                    out[name] = val
        out["sci_generic_a"] = float(self.dives * 100 + self.reached)
        return out

    def answer(self) -> list[bytes]:
        if self.index is None:
            return []
        new = self.decide()
        self.cache.update(new)
        t = self.values.get("m_present_time", 0.0)
        if self.t_resend is None or t - self.t_resend >= self.RESEND_S:
            self.t_resend = t
            new = dict(self.cache)                  # re-send everything we ever wrote
        pairs = [f"{self.index[n]}:{v:.15g}" for n, v in sorted(new.items())
                 if n in self.index]
        return [sentence("SW," + ",".join(pairs[i:i + 4])) for i in range(0, len(pairs), 4)]


def run(args) -> int:
    index = None
    if args.ini:
        with open(args.ini) as f:
            index = parse_ini(f.read())
    drv = Driver(args, index)
    end = time.monotonic() + args.max_wall_s if args.max_wall_s else None
    link = None
    buf = b""
    while end is None or time.monotonic() < end:
        if link is None:
            try:
                link = Link(args.target)
            except OSError as e:
                print(f"bsd: cannot open {args.target}: {e}", file=sys.stderr)
                return 1
        data = link.read(0.5)
        if data is None:
            print("bsd: link closed by the glider", flush=True)
            link.close()
            return 0
        buf += data
        replies, saw_sd = [], False
        while b"\n" in buf:
            raw, _, buf = buf.partition(b"\n")
            fields = parse(raw.decode("ascii", "replace").strip())
            if fields is None:
                continue
            kind = fields[0]
            if kind == "HI":
                replies += drv.on_hello()
            elif kind == "BY":
                drv.log("$BY: glider extctl stopped")
            elif kind == "FI":
                replies += drv.on_file_chunk(fields)
            elif kind == "SD":
                if drv.index is None and drv.fetching is None:
                    replies += drv.fetch_index()   # started after the glider's $HI
                drv.on_data(fields)
                saw_sd = True
            elif kind == "ER":
                drv.log("glider: $" + ",".join(fields))
        if saw_sd and drv.fetching is None:
            replies += drv.answer()
        if replies:
            link.write(b"".join(replies))          # one write per answer (lockstep-friendly)
    link.close()
    return 0


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("target", help="serial device path, or tcp:HOST:PORT")
    p.add_argument("--ini", help="the BSD's copy of extctl.ini (default: fetch it with $FR)")
    p.add_argument("--clearance", type=float, default=8.0,
                   help="dive target = shallowest water depth seen on a dive - this (m)")
    p.add_argument("--min-dive", type=float, default=4.0)
    p.add_argument("--max-dive", type=float, default=20.0)
    p.add_argument("--radius", type=float, default=40.0, help="waypoint reached within (m)")
    p.add_argument("--waypoint", action="append", metavar="LAT,LON",
                   default=None, help="decimal degrees; repeat (default: a Buzzards Bay triangle)")
    p.add_argument("--max-wall-s", type=float, default=0.0,
                   help="give up after this many wall-clock seconds (0: run until closed)")
    args = p.parse_args(argv)
    if args.waypoint is None:
        args.waypoint = ["41.5558,-70.6948", "41.5540,-70.6804", "41.5414,-70.6828"]
    return run(args)


if __name__ == "__main__":
    sys.exit(main())
