"""The extctl backseat-driver protocol, glider side (spec section 17), as pure Python.

- Framing: ``checksum``, ``frame`` (``$BODY*HH\\r\\n``), ``parse_line`` and the byte-stream
  ``LineDecoder`` (NUL/CR/LF stripped, retry from the last ``$``, overlong binary noise cut).
- ``ExtctlIni``: the ``extctl.ini`` index map (``mp``/``os``/``is`` sections, indices counted
  continuously across sections, ``baud``/``packet_size`` options) and value typing/formatting.
- ``ExtctlSession``: what the science computer's extctl proglet does with the sentences: ``$SD``
  cadence (changed values, packed into ``packet_size``), ``$SW``/``$MD`` turned into queued
  writes for the next control cycle, file reads (``$FR``/``$FI``/``$GO``), writes
  (``$FW``/``$FO``/``$NEXT``/``$FC``), ``$LS``, ``$TXT``, and ``$ER`` for everything it cannot
  accept. No transport and no Drake here: bytes in, bytes out (``augdrake.backseat`` moves
  them over a pty or TCP).

Project rules where the real firmware is undocumented (spec 17.4, 20.7): a rejected sentence
or pair is answered ``$ER,<reason>,<detail>`` (profile ``bsd``; old firmware only logs); ``$LS``
answers one ``$LS,<dir>,<name>:<bytes>[,...]`` per packet and a bare ``$LS,<dir>`` end marker;
a bare ``$FI`` also ends a transfer of a missing file after the ``$ER``.
"""

from __future__ import annotations

import base64
import binascii
import fnmatch
import math
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

from ..errors import InputError

MAX_PACKET = 725                 # spec 17.3: packet_size <= 725
FILE_CHUNK_RAW = 192             # 256 base64 characters per $FI chunk (spec 17.5)
# Project rules for what a backseat may ask (the firmware's limits are not documented): a file
# name part no longer than a Linux file system holds (NAME_MAX; the card itself is DOS 8.3,
# spec 2), files up to 8 MiB each way (2.4 h at 9600 baud; config and log files are KiB), and
# $MD words that fit the glider's 32-bit int.
MAX_NAME = 255
MAX_FILE = 8 * 1024 * 1024
MAX_MODE = 2 ** 31 - 1
_INT = re.compile(r"[+-]?[0-9]+\Z")
_FLOAT = re.compile(r"[+-]?([0-9]+\.?[0-9]*|\.[0-9]+)([eE][+-]?[0-9]+)?\Z")

# ------------------------------------------------------------------------------ framing


def checksum(body: str) -> int:
    """XOR of every byte between ``$`` and ``*`` (both excluded)."""
    c = 0
    for b in body.encode("latin-1"):
        c ^= b
    return c


def frame(body: str) -> bytes:
    """``$BODY*HH\\r\\n`` with upper-case hex."""
    return f"${body}*{checksum(body):02X}\r\n".encode("latin-1")


@dataclass(frozen=True)
class Sentence:
    kind: str                    # "SW", "MD", ... (upper case)
    fields: tuple[str, ...]      # everything after the type
    body: str


@dataclass(frozen=True)
class Invalid:
    reason: str                  # "bad checksum", "no checksum", "not a sentence", ...
    raw: str


def _validate(cand: str):
    if not cand.startswith("$"):
        return Invalid("not a sentence", cand)
    star = cand.rfind("*")       # the body may hold '*' ($LS patterns): split at the last one
    if star < 0:
        return Invalid("no checksum (truncated?)", cand)
    body, cs = cand[1:star], cand[star + 1:]
    if len(cs) != 2 or any(ch not in "0123456789abcdefABCDEF" for ch in cs):
        return Invalid("malformed checksum", cand)
    if not body or any(not (32 <= ord(ch) < 127) for ch in body):
        return Invalid("non-printable body", cand)
    if int(cs, 16) != checksum(body):
        return Invalid(f"bad checksum {cs.upper()} (expected {checksum(body):02X})", cand)
    parts = body.split(",")
    return Sentence(parts[0].upper(), tuple(parts[1:]), body)


def parse_line(line: str):
    """One received line (CR/LF/NUL already stripped or not) -> Sentence | Invalid.

    An invalid line is retried from its first and then its last ``$`` (boot noise and
    partial lines in front of a good sentence, spec 17.2)."""
    line = line.replace("\x00", "").strip("\r\n")
    first = _validate(line)
    if isinstance(first, Sentence):
        return first
    for k in (line.find("$"), line.rfind("$")):
        if k > 0:
            again = _validate(line[k:])
            if isinstance(again, Sentence):
                return again
    return first


class LineDecoder:
    """Bytes -> lines. A line longer than ``max_line`` without a line end is binary noise:
    it is cut and reported rather than buffered forever."""

    def __init__(self, max_line: int = 2 * MAX_PACKET):
        self.max_line = max_line
        self._buf = bytearray()

    def feed(self, data: bytes) -> list[str]:
        self._buf += data.replace(b"\x00", b"")
        out = []
        while True:
            cut = [i for i in (self._buf.find(b"\n"), self._buf.find(b"\r")) if i >= 0]
            if not cut:
                break
            i = min(cut)
            line = bytes(self._buf[:i])
            del self._buf[:i + 1]
            if line:
                out.append(line.decode("latin-1"))
        if len(self._buf) > self.max_line:
            out.append(bytes(self._buf).decode("latin-1"))   # validated (and rejected) later
            self._buf.clear()
        return out

    def reset(self) -> None:
        self._buf.clear()

    @property
    def pending(self) -> int:
        return len(self._buf)


# ------------------------------------------------------------------------------ extctl.ini

SECTIONS = ("mp", "os", "is")
_FLOAT64_UNITS = {"lat", "lon", "timestamp", "x"}
_INT_UNITS = {"byte", "enum"}


@dataclass(frozen=True)
class IniEntry:
    index: int
    name: str
    units: str
    section: str
    line: int

    @property
    def kind(self) -> str:
        """float64 | float32 | int8 (spec 17.3 value typing)."""
        u = self.units.lower()
        if u in _INT_UNITS:
            return "int8"
        if u in _FLOAT64_UNITS:
            return "float64"
        return "float32"

    @property
    def writable(self) -> bool:
        return self.section in ("mp", "os")

    def format(self, v: float) -> str:
        if self.kind == "int8":
            return str(int(round(v)))
        if self.kind == "float64":
            return f"{v:.15g}"
        return f"{v:.7g}"

    def range_problem(self, v: float) -> str | None:
        """Why ``v`` does not fit this entry's type (spec 17.3 value typing), or None: an int8
        cannot hold 300, a float32 overflows past 3.4e38 (the BSD is told, not clamped)."""
        if self.kind == "int8" and not -128 <= round(v) <= 127:
            return f"{v:g} does not fit int8 ({self.units})"
        if self.kind == "float32" and abs(v) > 3.4028234663852886e38:
            return f"{v:g} overflows float32 ({self.units})"
        return None

    def coerce(self, v: float) -> float:
        if self.kind == "int8":
            return float(max(-128, min(127, int(round(v)))))
        return v


@dataclass
class ExtctlIni:
    entries: list[IniEntry]
    baud: int = 9600
    packet_size: int = 600
    path: str | None = None

    def __post_init__(self):
        self.by_index = {e.index: e for e in self.entries}
        self.by_name = {e.name: e for e in self.entries}

    @property
    def inputs(self) -> list[IniEntry]:
        """``is`` sensors: what the glider sends in ``$SD``."""
        return [e for e in self.entries if e.section == "is"]

    def index(self, name: str) -> int:
        return self.by_name[name.lower()].index


def parse_extctl_ini(text: str, path: str | None = None, *, profile: str = "bsd") -> ExtctlIni:
    """Parse extctl.ini text. Errors are InputErrors naming file and line."""
    entries: list[IniEntry] = []
    opts = {"baud": 9600, "packet_size": 600}
    section = None
    want_option = None
    for ln, raw in enumerate(text.splitlines(), 1):
        line = raw.split("#", 1)[0].strip().lstrip("\ufeff")
        if not line:
            continue
        tok = line.split()
        key = tok[0].lower()
        if want_option is not None:
            try:
                opts[want_option] = int(tok[0])
            except ValueError:
                raise InputError(f"{want_option} needs an integer, got {tok[0]!r}", file=path,
                                 line=ln, field=want_option) from None
            want_option = None
            continue
        if key in opts:
            if len(tok) > 1:                 # project rule: "baud 9600" on one line
                try:
                    opts[key] = int(tok[1])
                except ValueError:
                    raise InputError(f"{key} needs an integer, got {tok[1]!r}", file=path,
                                     line=ln, field=key) from None
            else:
                want_option = key
            continue
        if key in SECTIONS and len(tok) == 1:
            if profile != "bsd" and key == "mp":
                raise InputError("the mp section needs profile bsd (newer firmware)", file=path,
                                 line=ln, field="mp")
            if profile != "bsd" and section is None and key != "os":
                raise InputError("old-firmware extctl.ini must start with the os section",
                                 file=path, line=ln, field=key)
            section = key
            continue
        if section is None:
            raise InputError(f"entry {tok[0]!r} before any mp/os/is section", file=path,
                             line=ln, field=tok[0])
        if len(tok) > 2:
            raise InputError(f"expected 'name units', got {line!r}", file=path, line=ln,
                             field=tok[0])
        if len(tok) == 1 and section != "mp":
            raise InputError(f"{tok[0]}: units missing (only mp entries may omit them)",
                             file=path, line=ln, field=tok[0])
        name = tok[0].lower()
        if name in {e.name for e in entries}:
            raise InputError(f"{name} listed twice", file=path, line=ln, field=name)
        entries.append(IniEntry(len(entries), name, tok[1] if len(tok) > 1 else "X", section,
                                ln))
    if want_option is not None:
        raise InputError(f"{want_option} without a value at end of file", file=path,
                         field=want_option)
    limit = 64 if profile == "bsd" else 32
    if len(entries) > limit:
        raise InputError(f"{len(entries)} entries, at most {limit} for profile {profile}",
                         file=path, line=entries[limit].line, field=entries[limit].name)
    if not 16 <= opts["packet_size"] <= MAX_PACKET:
        raise InputError(f"packet_size {opts['packet_size']} outside 16..{MAX_PACKET}",
                         file=path, field="packet_size")
    return ExtctlIni(entries, opts["baud"], opts["packet_size"], path)


def load_extctl_ini(path, *, profile: str = "bsd") -> ExtctlIni:
    p = Path(path)
    try:
        text = p.read_text(encoding="latin-1")
    except OSError as e:
        raise InputError(f"cannot read extctl.ini: {e.strerror}", file=str(p)) from None
    return parse_extctl_ini(text, str(p), profile=profile)


# Where a card keeps the science computer's config, relative to the flight card (the folder
# holding missions/): inside it, or, as on the glider's own cards, science/ beside flight/.
_SCIENCE_CONFIG = (("science", "config"), ("config",), ("..", "science", "config"))


def science_config_dirs(card_root) -> list[Path]:
    """The science ``config`` folders of a flight card that exist, in search order:
    ``<card>/science/config``, ``<card>/config``, ``<card>/../science/config`` (the real card
    layout: ``flight/`` and ``science/`` side by side), any case."""
    root = Path(card_root)
    out = []
    for parts in _SCIENCE_CONFIG:
        base = root.parent if parts[0] == ".." else root
        d = resolve_ci(base, parts[1:] if parts[0] == ".." else parts)
        if d is not None and d.is_dir() and d not in out:
            out.append(d)
    return out


def _find_science_file(card_root, name: str) -> Path | None:
    for d in science_config_dirs(card_root):
        p = resolve_ci(d, (name,))
        if p is not None and p.is_file():
            return p
    return None


def find_extctl_ini(card_root) -> Path | None:
    """The flight card's ``extctl.ini`` (``science_config_dirs``), any case."""
    return _find_science_file(card_root, "extctl.ini")


def find_proglets_dat(card_root) -> Path | None:
    return _find_science_file(card_root, "proglets.dat")


def proglet_start_sensor(path, proglet: str = "extctl") -> str:
    """The start sensor of ``proglet`` in a science ``proglets.dat`` (spec 2: read to find
    extctl's start sensor). Reading (project rule; the file's grammar is not published): a
    block opens with ``proglet = <name>`` and holds ``key = value`` lines; its
    ``start_snsr`` (or ``start_sensor``) value names the sensor, units in parentheses
    dropped. Without one, the science computer's naming rule ``c_<proglet>_on``. A file
    that does not list the proglet is an error naming the file."""
    p = Path(path)
    try:
        text = p.read_text(encoding="latin-1")
    except OSError as e:
        raise InputError(f"cannot read proglets.dat: {e.strerror}", file=str(p)) from None
    block = None
    found = None
    for ln, raw in enumerate(text.splitlines(), 1):
        line = raw.split("#", 1)[0].strip()
        key, eq, value = (t.strip() for t in line.partition("="))
        if not eq:
            continue
        key, value = key.lower(), value.split()[0].lower() if value.split() else ""
        if key == "proglet":
            block = value
            if value == proglet and found is None:
                found = f"c_{proglet}_on"
        elif block == proglet and key in ("start_snsr", "start_sensor") and value:
            found = value.split("(", 1)[0]
    if found is None:
        raise InputError(f"proglets.dat has no '{proglet}' proglet", file=str(p),
                         field="proglet")
    return found


def resolve_ci(root: Path, parts) -> Path | None:
    """Case-insensitive path below ``root`` (8.3 names on the card); None if missing."""
    cur = root
    for part in parts:
        if not cur.is_dir():
            return None
        exact = cur / part
        if exact.exists():
            cur = exact
            continue
        low = part.lower()
        hit = [c for c in cur.iterdir() if c.name.lower() == low]
        if not hit:
            return None
        cur = hit[0]
    return cur


# ------------------------------------------------------------------------------ the session


@dataclass
class Write:
    """A value for the controller, applied at step 3 of the next cycle."""
    name: str
    value: float


@dataclass
class ModeBits:
    """``$MD,mask,value``: u_mission_mode = (u_mission_mode & ~mask) | (value & mask)."""
    mask: int
    value: int

    def apply(self, mode: int) -> int:
        return (mode & ~self.mask) | (self.value & self.mask)


@dataclass
class _Download:
    name: str
    data: bytes
    pos: int = 0
    acked: bool = False          # the BSD has answered a chunk with $GO
    pos_at_tick: int = -1        # pos at the previous control cycle


@dataclass
class _Upload:
    path: Path
    chunks: list[bytes] = field(default_factory=list)


def _safe_parts(text: str) -> list[str] | None:
    """A backseat's relative path as parts, or None if it climbs out (``..``), is absolute or
    has a part no file system can hold."""
    parts = [p for p in text.replace("\\", "/").split("/") if p not in ("", ".")]
    if any(p == ".." or len(p.encode("latin-1")) > MAX_NAME for p in parts) or \
            text.startswith(("/", "\\")):
        return None
    return parts


def _inside(p: Path, roots) -> bool:
    """Whether ``p`` (symlinks followed) lies in one of ``roots``: a link on the card must not
    hand the backseat a file elsewhere."""
    try:
        real = p.resolve()
        return any(real.is_relative_to(r.resolve()) for r in roots)
    except (OSError, RuntimeError):          # a symlink loop
        return False


def _int_field(text: str) -> int | None:
    """A decimal integer as the glider's C code reads it: digits only (not Python's
    underscores or spaces), at most 20 of them."""
    return int(text) if len(text) <= 20 and _INT.match(text) else None


def _float_field(text: str) -> float | None:
    """A decimal number (no 'inf', 'nan', underscores); may still overflow to inf."""
    return float(text) if len(text) <= 64 and _FLOAT.match(text) else None


def _clean(text: str, n: int = 60) -> str:
    """Text safe inside a sentence body (no framing characters, printable)."""
    t = "".join(ch if 32 <= ord(ch) < 127 and ch not in "$*," else "?" for ch in text)
    return t[:n]


class ExtctlSession:
    """Glider side of one extctl link.

    ``card_root``: the mission's flight card (``$FR`` reads below it; no dir = the science
    ``config`` folder). ``write_root``: where ``$FW`` files go (``<write_root>/<dir>/<name>``,
    default dir ``logs``); None refuses writes. ``on_log(level, text)`` receives every event
    ("debug" echoes of good sentences, "warning" for everything rejected). ``check(name,
    value)``: why a ``$SW`` value must not reach the mission (``sane.check_write``), or None;
    without it only non-finite values are refused."""

    def __init__(self, ini: ExtctlIni, *, profile: str = "bsd", card_root=None,
                 write_root=None, on_log: Callable[[str, str], None] | None = None,
                 check: Callable[[str, float], str | None] | None = None):
        self.ini = ini
        self.profile = profile
        self.newer = profile == "bsd"
        self.card_root = Path(card_root) if card_root is not None else None
        self.write_root = Path(write_root) if write_root is not None else None
        self.on_log = on_log or (lambda level, text: None)
        self.check = check
        self.decoder = LineDecoder(max_line=2 * MAX_PACKET)
        self.out = bytearray()
        self.pending: list[Write | ModeBits] = []
        self.sent: dict[int, str] = {}
        self.download: _Download | None = None
        self.upload: _Upload | None = None
        self.stats = {"sentences": 0, "invalid": 0, "rejected": 0, "errors_sent": 0,
                      "sd_sent": 0}
        self._missing_warned: set[str] = set()
        self._last_written: dict[str, str] = {}

    # ---------------------------------------------------------------- glider -> BSD
    def send(self, body: str) -> None:
        self.out += frame(body)

    def error(self, reason: str, detail: str = "") -> None:
        self.stats["rejected"] += 1
        self.on_log("warning", f"rejected: {reason}{': ' + detail if detail else ''}")
        if self.newer:
            self.stats["errors_sent"] += 1
            self.send("ER," + _clean(reason) + ("," + _clean(detail) if detail else ""))

    def hello(self, sensors: dict) -> None:
        """Link up: ``$HI`` then every ``is`` sensor once."""
        self.decoder.reset()
        self.download = None
        self.sent.clear()
        self.send("HI")
        self.on_log("info", "link up: $HI")
        self.sd(sensors, full=True)

    def resync(self, sensors: dict) -> None:
        """A new listener on a link that is already up: every ``is`` sensor once, no ``$HI``
        (partial input and a file transfer of the old listener are dropped)."""
        self.decoder.reset()
        self.download = None
        self.sent.clear()
        self.on_log("info", "new listener: every is sensor again")
        self.sd(sensors, full=True)

    def bye(self) -> None:
        self.send("BY")
        self.on_log("info", "link down: $BY")

    def sd(self, sensors: dict, *, full: bool = False) -> int:
        """Queue ``$SD`` sentences with the ``is`` values that changed since last sent (all
        of them if ``full``), packed into ``packet_size``. Returns the number of pairs."""
        pairs = []
        for e in self.ini.inputs:
            v = sensors.get(e.name)
            if v is None or v != v:
                if e.name not in self._missing_warned:
                    self._missing_warned.add(e.name)
                    self.on_log("warning", f"{e.name} (index {e.index}) has no value: not sent")
                continue
            txt = e.format(v)
            if full or self.sent.get(e.index) != txt:
                pairs.append(f"{e.index}:{txt}")
                self.sent[e.index] = txt
        limit = self.ini.packet_size - 6            # '$' '*HH' CR LF
        body = "SD"
        for p in pairs:
            if len(body) + 1 + len(p) > limit and body != "SD":
                self.send(body)
                self.stats["sd_sent"] += 1
                body = "SD"
            body += "," + p
        if body != "SD":
            self.send(body)
            self.stats["sd_sent"] += 1
        return len(pairs)

    def take_output(self) -> bytes:
        data = bytes(self.out)
        self.out.clear()
        return data

    def take_pending(self) -> list:
        p, self.pending = self.pending, []
        return p

    # ---------------------------------------------------------------- BSD -> glider
    def feed(self, data: bytes) -> int:
        """Process received bytes; returns the number of complete lines seen."""
        lines = self.decoder.feed(data)
        for line in lines:
            self.handle_line(line)
        return len(lines)

    def handle_line(self, line: str) -> None:
        item = parse_line(line)
        if isinstance(item, Invalid):
            self.stats["invalid"] += 1
            if self.upload is not None and line.lstrip("\x00").startswith("$FO"):
                # spec 17.5: a corrupt chunk restarts the transfer
                self.on_log("warning", f"corrupt $FO chunk: upload of {self.upload.path.name} "
                                       "dropped")
                self.upload = None
            self.error(item.reason, item.raw[:40])
            return
        self.stats["sentences"] += 1
        self.on_log("debug", f"<- ${item.body}")
        handler = getattr(self, "_on_" + item.kind, None)
        if handler is None or (not self.newer and item.kind in ("GO", "LS", "TXT")):
            self.error("unknown sentence", item.kind)
            return
        handler(item.fields)

    def _on_SW(self, fields):
        if not fields:
            return self.error("empty SW")
        for pair in fields:
            i_txt, sep, v_txt = pair.partition(":")
            i, v = _int_field(i_txt), _float_field(v_txt)
            if not sep or i is None or v is None or not math.isfinite(v):
                self.error("bad SW pair", pair)
                continue
            e = self.ini.by_index.get(i)
            if e is None:
                self.error("unknown index", str(i))
            elif not e.writable:
                self.error("index not writable", f"{i} {e.name}")
            elif (why := e.range_problem(v) or
                  (self.check(e.name, e.coerce(v)) if self.check else None)):
                self.error("value refused", f"{i} {e.name}: {why}")
            else:
                self.pending.append(Write(e.name, e.coerce(v)))
                txt = e.format(v)
                # the 16 s re-sends and heartbeats repeat values: only changes are news
                level = "debug" if self._last_written.get(e.name) == txt else "info"
                self._last_written[e.name] = txt
                self.on_log(level, f"{e.name} = {txt} (next cycle)")

    def _on_MD(self, fields):
        mask, value = (_int_field(f) for f in fields) if len(fields) == 2 else (None, None)
        if mask is None or value is None or not (0 <= mask <= MAX_MODE and
                                                 0 <= value <= MAX_MODE):
            return self.error("bad MD", ",".join(fields))
        self.pending.append(ModeBits(mask, value))
        self.on_log("info", f"u_mission_mode bits mask {mask} value {value} (next cycle)")

    # files -------------------------------------------------------------
    def _card_folders(self) -> list[Path]:
        """What the backseat may read: the flight card and its science config folders (one
        of which may sit beside the card, spec 2)."""
        return [self.card_root] + science_config_dirs(self.card_root)

    def _read_path(self, name: str, dirname: str | None) -> Path | None:
        if self.card_root is None:
            return None
        parts = _safe_parts(name)
        if parts is None or len(parts) != 1:
            return None
        if dirname:
            dparts = _safe_parts(dirname)
            if dparts is None:
                return None
            p = resolve_ci(self.card_root, dparts + parts)
            p = p if p is not None and p.is_file() else None
        else:
            p = _find_science_file(self.card_root, parts[0])
        return p if p is not None and _inside(p, self._card_folders()) else None

    def _on_FR(self, fields):
        if not fields or not fields[0]:
            return self.error("FR without a file name")
        if len(fields) > 1 and not self.newer:
            return self.error("FR with a directory needs newer firmware")
        name = fields[0]
        why, data = "file not found", None
        try:
            p = self._read_path(name, fields[1] if len(fields) > 1 else None)
            if p is not None and p.stat().st_size > MAX_FILE:
                why = "file too large"
            elif p is not None:
                data = p.read_bytes()
        except OSError as e:                   # the card's trouble, not the mission's
            why = f"cannot read file ({e.strerror or e})"
        if data is None:
            self.error(why, name)
            self.send("FI")
            return
        self.download = _Download(name, data)
        self.on_log("info", f"sending {p} ({len(self.download.data)} bytes)")
        if self.newer:
            self._next_chunk()
            if self.download is not None:
                self.download.pos_at_tick = self.download.pos
        else:
            while self.download is not None:
                self._next_chunk()

    def _next_chunk(self):
        d = self.download
        chunk = d.data[d.pos:d.pos + FILE_CHUNK_RAW]
        if chunk:
            d.pos += len(chunk)
            self.send("FI," + base64.b64encode(chunk).decode("ascii"))
        else:
            self.send("FI")
            self.on_log("info", f"sent {d.name}")
            self.download = None

    def _on_GO(self, fields):
        if self.download is None:
            return self.error("GO without a file transfer")
        self.download.acked = True
        self._next_chunk()

    def tick(self) -> None:
        """Once per control cycle. Newer firmware sends the next ``$FI`` chunk after the
        BSD's ``$GO`` (spec 17.5); a BSD written for the older exchange never sends one. Project
        rule: a chunk left unacknowledged for a whole cycle is followed by the next one, so
        such a BSD still gets the file (one chunk per cycle)."""
        d = self.download
        if d is None:
            return
        if d.pos == d.pos_at_tick:
            self._next_chunk()
        if self.download is not None:
            self.download.pos_at_tick = self.download.pos

    @property
    def busy(self) -> bool:
        """A transfer in which the BSD answers each chunk ($GO handshake, $FO/$NEXT)."""
        return (self.download is not None and self.download.acked) or self.upload is not None

    def _on_FW(self, fields):
        if not fields or not fields[0]:
            return self.error("FW without a file name")
        if self.write_root is None:
            return self.error("no writable card", fields[0])
        parts = _safe_parts(fields[0])
        dparts = _safe_parts(fields[1]) if len(fields) > 1 and self.newer else ["logs"]
        if parts is None or len(parts) != 1 or dparts is None or \
                not _inside(self.write_root.joinpath(*dparts, parts[0]), [self.write_root]):
            return self.error("bad file name", ",".join(fields))
        path = self.write_root.joinpath(*dparts, parts[0])
        self.upload = _Upload(path)
        self.on_log("info", f"receiving {path}")

    def _on_FO(self, fields):
        if self.upload is None:
            return self.error("FO without FW")
        try:
            chunk = base64.b64decode(fields[0] if fields else "", validate=True)
        except (binascii.Error, ValueError):
            self.upload = None
            return self.error("bad base64 in FO: upload dropped")
        self.upload.chunks.append(chunk)
        if sum(map(len, self.upload.chunks)) > MAX_FILE:
            self.upload = None
            return self.error("file too large: upload dropped")
        if self.newer:
            self.send("NEXT")

    def _on_FC(self, fields):
        if self.upload is None:
            return self.error("FC without FW")
        u, self.upload = self.upload, None
        data = b"".join(u.chunks)
        try:
            u.path.parent.mkdir(parents=True, exist_ok=True)
            u.path.write_bytes(data)
        except OSError as e:                   # a folder of that name, a full disk, ...
            return self.error("cannot write file", f"{u.path.name}: {e.strerror or e}")
        self.on_log("info", f"wrote {u.path} ({len(data)} bytes)")

    def _on_LS(self, fields):
        dirname = fields[0] if fields else ""
        pattern = fields[1] if len(fields) > 1 and fields[1] else "*"
        dparts = _safe_parts(dirname) if dirname else []
        try:
            d = resolve_ci(self.card_root, dparts) if self.card_root and dparts is not None \
                else None
            if d is None or not d.is_dir() or not _inside(d, [self.card_root]):
                return self.error("no such directory", dirname)
            names = sorted(f"{p.name}:{p.stat().st_size}" for p in d.iterdir()
                           if p.is_file() and fnmatch.fnmatch(p.name.lower(), pattern.lower()))
        except OSError as e:
            return self.error("cannot list directory", f"{dirname}: {e.strerror or e}")
        limit = self.ini.packet_size - 6
        body = f"LS,{_clean(dirname)}"
        head = body
        for n in names:
            if len(body) + 1 + len(n) > limit and body != head:
                self.send(body)
                body = head
            body += "," + _clean(n, 200)
        if body != head:
            self.send(body)
        self.send(head)

    def _on_TXT(self, fields):
        self.on_log("info", "BSD says: " + ",".join(fields))
