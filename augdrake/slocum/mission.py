"""Parser and linter for Slocum ``.mi`` mission files and ``.ma`` argument files (spec 3-7).

``parse_mission`` never raises for problems in the files: it collects every problem as a
``Diagnostic`` (error / warning / info with file:line) so ``augdrake mission check`` can show
them all. ``load_mission`` is the strict entry point used by the simulator: it raises the first
error as an ``InputError`` naming file, line and field.

Argument precedence (project rule, spec 5.3): defaults < ``.mi`` b_args < ``.ma`` b_args,
regardless of line order. Sensor precedence (spec 4.2): defaults < autoexec.mi < ``.mi`` sensor
lines < ``.ma`` sensor lines. Every resolved value remembers where it came from.
"""

from __future__ import annotations

import calendar
import difflib
import math
import re
from dataclasses import dataclass, field, replace
from pathlib import Path

from ..errors import InputError
from ..geo import check_utm, utm_band_latitudes, utm_band_letter, utm_to_latlon
from . import defaults as D
from .masterdata import read_masterdata

INVALID_LATLON = 69696969.0

_NAME_RE = re.compile(r"^([A-Za-z_][A-Za-z0-9_]*)(?:\(([^)]*)\))?$")
_NUM_RE = re.compile(r"^[+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?$")
_KEYWORDS = ("sensor:", "behavior:", "b_arg:")


@dataclass(frozen=True)
class Diagnostic:
    level: str          # "error" | "warning" | "info"
    message: str
    file: str | None = None
    line: int | None = None
    field: str | None = None

    def one_line(self) -> str:
        where = ""
        if self.file:
            where = f"{self.file}:{self.line}: " if self.line is not None else f"{self.file}: "
        what = f"{self.field}: " if self.field else ""
        return f"{where}{self.level}: {what}{self.message}"


@dataclass(frozen=True)
class ArgValue:
    """A resolved b_arg or sensor value and where it came from."""
    value: float
    unit: str
    origin: str                 # "default" | "masterdata" | "autoexec" | "mi" | "ma"
    file: str | None = None
    line: int | None = None
    # u_mission_param_* the value refers to (spec 7), decided by the parser under the profile
    ref: str | None = None

    def where(self) -> str:
        if self.origin == "default":
            return "default"
        return f"{Path(self.file).name}:{self.line}" if self.file else self.origin


@dataclass(frozen=True)
class Waypoint:
    """One goto_list waypoint. units 2: x = longitude, y = latitude (signed DDMM.MMMM);
    units 0: LMC metres (x east, y north); units 1: UTM (x easting, y northing) in zone
    ``utm_zd`` and band ``utm_zc`` (Slocum's byte: the band letter's index from A = 0)."""
    x: float
    y: float
    units: int
    file: str | None = None
    line: int | None = None
    utm_zd: int = 19
    utm_zc: int = 19

    @property
    def lat_deg(self) -> float:
        return ddmm_to_deg(self.y)

    @property
    def lon_deg(self) -> float:
        return ddmm_to_deg(self.x)


@dataclass
class BehaviorSpec:
    name: str
    index: int                              # 1-based position in the .mi = priority
    file: str
    line: int
    args: dict[str, ArgValue] = field(default_factory=dict)
    ma_file: str | None = None
    waypoints: list[Waypoint] = field(default_factory=list)
    generated_ma: str | None = None         # a firmware-written .ma not on the card yet

    @property
    def instance(self) -> str:
        return f"{self.name}_{self.index}"

    def value(self, name: str) -> float:
        return self.args[name].value


@dataclass
class Mission:
    path: str
    behaviors: list[BehaviorSpec] = field(default_factory=list)
    sensors: dict[str, ArgValue] = field(default_factory=dict)
    diagnostics: list[Diagnostic] = field(default_factory=list)
    glider_name: str | None = None
    installed: list[str] = field(default_factory=list)
    autoexec: str | None = None
    mafiles: str | None = None
    masterdata: str | None = None
    profile: D.Profile = field(default_factory=lambda: D.PROFILES["twr-10.5"], repr=False)

    @property
    def name(self) -> str:
        return Path(self.path).stem

    @property
    def errors(self) -> list[Diagnostic]:
        return [d for d in self.diagnostics if d.level == "error"]

    @property
    def warnings(self) -> list[Diagnostic]:
        return [d for d in self.diagnostics if d.level == "warning"]

    def raise_errors(self) -> None:
        if self.errors:
            d = self.errors[0]
            more = f" (and {len(self.errors) - 1} more errors)" if len(self.errors) > 1 else ""
            raise InputError(d.message + more, file=d.file, line=d.line, field=d.field)

    @property
    def is_loadmission(self) -> bool:
        """A "loadmission" file: sensor lines only, no behaviors (sci_on.mi, loadsim.mi ...).
        GliderDOS applies it with ``loadmission``; it has nothing to fly."""
        return not self.behaviors and not self.errors

    def require_behaviors(self) -> None:
        """For flying: a loadmission file is valid but has no behavior stack, and a mission
        that reads a firmware-written .ma (breadcr.mi) needs that file first."""
        if not self.behaviors:
            raise InputError(f"{Path(self.path).name} sets {len(self.sensors)} sensor(s) and has "
                             "no behaviors (a loadmission file): nothing to fly; apply it with "
                             "the console's 'loadmission' or put its sensor lines in the "
                             "mission", file=self.path)
        for b in self.behaviors:
            if b.generated_ma:
                raise InputError(f"{b.instance} reads {b.generated_ma}, which the glider "
                                 f"writes itself ({D.GENERATED_MA[b.generated_ma]}); put one "
                                 f"in {self.mafiles} to fly this mission", file=self.path,
                                 line=b.line, field="args_from_file")

    def sensor(self, name: str) -> float:
        """Initial value of a sensor after all file layers (the profile's table otherwise)."""
        name = name.lower()
        if name in self.sensors:
            return self.sensors[name].value
        return self.profile.sensors[name].default

    def initial_sensors(self) -> dict[str, float]:
        """The controller's sensor state at load: every sensor the simulator models, at the
        profile's default (a --masterdata file's, if given), under the mission's layers."""
        table = self.profile.sensors            # every profile carries the modelled ones
        s = {k: table[k].default for k in D.ENGINE_SENSORS}
        for k, av in self.sensors.items():
            s[k] = av.value
        return s

    @property
    def deep_pump(self) -> bool:
        return any(i in ("de_pump", "de_oil_vol", "deep_pump") for i in self.installed)


# --------------------------------------------------------------------------------------------
# DDMM conversions (spec 6.1)

def ddmm_to_deg(v: float) -> float:
    a = abs(v)
    return math.copysign(math.floor(a / 100.0) + (a % 100.0) / 60.0, v)


def deg_to_ddmm(d: float) -> float:
    a = abs(d)
    deg = math.floor(a)         # once: six positions a cycle are converted
    return math.copysign(deg * 100.0 + (a - deg) * 60.0, d)


def check_ddmm(v: float, kind: str) -> str | None:
    """Problem with a DDMM value ('lat' or 'lon'), or None."""
    if v == INVALID_LATLON:
        return f"{v:g} is the glider's 'invalid position' sentinel, not a {kind}"
    a = abs(v)
    if (a % 100.0) >= 60.0:
        return f"{kind} {v:g}: minutes {a % 100.0:g} must be < 60 (format is signed DDMM.MMMM)"
    deg = abs(ddmm_to_deg(v))
    lim = 90.0 if kind == "latitude" else 180.0
    if deg > lim:
        return f"{kind} {v:g} is {deg:g} degrees, beyond +-{lim:g}"
    return None


# --------------------------------------------------------------------------------------------
# Lexing (spec 3)

class _Ctx:
    """Diagnostics sink for one parse."""

    def __init__(self, strict: bool = False, lenient: bool = False,
                 profile: D.Profile | None = None):
        self.strict = strict        # names not in the firmware's table are errors
        self.lenient = lenient      # disallowed codes and stray tokens are only warnings
        self.profile = profile or D.PROFILES["twr-10.5"]
        self.diags: list[Diagnostic] = []

    def error(self, msg, file=None, line=None, field=None):
        self.diags.append(Diagnostic("error", msg, file, line, field))

    def warn(self, msg, file=None, line=None, field=None):
        self.diags.append(Diagnostic("warning", msg, file, line, field))

    def info(self, msg, file=None, line=None, field=None):
        self.diags.append(Diagnostic("info", msg, file, line, field))

    def value_error(self, msg, file=None, line=None, field=None):
        """A wrong value or token: an error, a warning only when lenient."""
        (self.warn if self.lenient else self.error)(msg, file, line, field)

    def not_in_table(self, what, file=None, line=None, field=None, then=""):
        """A name the selected firmware's table does not define: a warning, an error only
        when strict (issue 21: the glider may know names a table lacks)."""
        (self.error if self.strict else self.warn)(
            f"{what} is not in {self.profile.table}{then}", file, line, field)


def _read_lines(path: Path, ctx: _Ctx) -> list[tuple[int, str, str]]:
    """(line number, raw line without comment, comment-stripped line) for every line."""
    raw = path.read_bytes()
    if raw.startswith(b"\xef\xbb\xbf"):
        raw = raw[3:]
    try:
        text = raw.decode("ascii")
    except UnicodeDecodeError:
        ctx.warn("file is not plain ASCII; non-ASCII characters were read as Latin-1",
                 str(path))
        text = raw.decode("latin-1")
    out = []
    for i, line in enumerate(text.split("\n"), start=1):
        line = line.rstrip("\r")
        out.append((i, line, line.split("#", 1)[0]))
    return out


def _parse_number(tok: str) -> float | None:
    """The decimal number of spec 3.6, or None. A number beyond a double's range reads as
    +-inf (callers reject it with ``_overflow``): the firmware stores every value as a double,
    so such a value has no meaning on the glider."""
    if _NUM_RE.match(tok):
        return float(tok)
    return None


def _overflow(tok: str) -> str:
    return (f"value '{tok[:40]}' is beyond the range of a number (a double reaches about "
            "1.8e308)")


def _split_keyword(tokens: list[str], file, line, ctx) -> list[str]:
    """Accept a keyword glued to its name (``b_arg:foo(m)``) with a warning (spec 3.4)."""
    t0 = tokens[0].lower()
    for kw in _KEYWORDS:
        if t0.startswith(kw) and len(t0) > len(kw):
            ctx.warn(f"'{kw}' should be followed by a space", file, line)
            return [kw, tokens[0][len(kw):]] + tokens[1:]
    return tokens


def _name_value(tokens: list[str], file, line, ctx, what: str):
    """Parse ``name[(units)] value`` from tokens after the keyword. Returns (name, unit, value)
    or None after reporting the problem."""
    if not tokens:
        ctx.error(f"{what} line has no name and value", file, line)
        return None
    # "name (units)" with a space: merge with a warning (spec 3.5)
    if len(tokens) >= 2 and tokens[1].startswith("(") and tokens[1].endswith(")") \
            and "(" not in tokens[0]:
        ctx.warn(f"space between '{tokens[0]}' and its units '{tokens[1]}'", file, line,
                 tokens[0].lower())
        tokens = [tokens[0] + tokens[1]] + tokens[2:]
    m = _NAME_RE.match(tokens[0])
    if not m:
        ctx.error(f"'{tokens[0]}' is not a valid {what} name (letters, digits, '_', optional "
                  "'(units)')", file, line)
        return None
    name, unit = m.group(1).lower(), (m.group(2) or "")
    if len(tokens) < 2:
        ctx.error("no value given", file, line, name)
        return None
    value = _parse_number(tokens[1])
    if value is None:
        ctx.error(f"value '{tokens[1]}' is not a number", file, line, name)
        return None
    if not math.isfinite(value):
        ctx.error(_overflow(tokens[1]), file, line, name)
        return None
    if len(tokens) > 2:
        ctx.value_error(f"unexpected text after the value: '{' '.join(tokens[2:])}'",
                         file, line, name)
    return name, unit, value


# --------------------------------------------------------------------------------------------
# .ma files (spec 5)

@dataclass
class _MaContent:
    args: dict[str, ArgValue] = field(default_factory=dict)
    sensors: dict[str, ArgValue] = field(default_factory=dict)
    waypoints: list[Waypoint] = field(default_factory=list)
    has_waypoint_block: bool = False


def parse_ma(path: Path, behavior: str, ctx: _Ctx) -> _MaContent:
    f = str(path)
    out = _MaContent()
    header_seen = False
    block = None          # None | "b_arg" | "waypoints"
    seen_blocks: set[str] = set()
    for ln, _raw, text in _read_lines(path, ctx):
        s = text.strip()
        if not s:
            continue
        low = s.lower()
        if not header_seen:
            m = re.match(r"^behavior_name\s*=\s*(\S+)\s*$", s, re.IGNORECASE)
            if not m:
                ctx.error(f"first line must be 'behavior_name={behavior}', found '{s}'", f, ln)
                return out
            header_seen = True
            if m.group(1).lower() != behavior:
                ctx.value_error(f"file is for behavior '{m.group(1)}' but is included by "
                                 f"'{behavior}'", f, ln, "behavior_name")
            continue
        tag = re.match(r"^<\s*(start|end)\s*:\s*(b_arg|waypoints)\s*>$", low)
        if tag:
            kind, name = tag.groups()
            if kind == "start":
                if block is not None:
                    ctx.error(f"<start:{name}> inside an open <start:{block}> block", f, ln)
                if name in seen_blocks:
                    ctx.error(f"second <start:{name}> block (each block may appear once)", f, ln)
                if name == "waypoints" and behavior != "goto_list":
                    ctx.error("waypoint blocks are only legal for goto_list", f, ln)
                block = name
                seen_blocks.add(name)
                if name == "waypoints":
                    out.has_waypoint_block = True
            else:
                if block != name:
                    ctx.error(f"<end:{name}> without a matching <start:{name}>", f, ln)
                block = None
            continue
        tokens = s.split()
        if block == "waypoints":
            _waypoint_line(tokens, f, ln, ctx, out.waypoints)
            continue
        tokens = _split_keyword(tokens, f, ln, ctx)
        kw = tokens[0].lower()
        if kw == "b_arg:" and block == "b_arg":
            nv = _name_value(tokens[1:], f, ln, ctx, "b_arg")
            if nv:
                name, unit, value = nv
                if name in out.args:
                    ctx.warn(f"b_arg given twice in this file; line {ln} wins over line "
                             f"{out.args[name].line}", f, ln, name)
                out.args[name] = ArgValue(value, unit, "ma", f, ln)
        elif kw == "sensor:":
            nv = _name_value(tokens[1:], f, ln, ctx, "sensor")
            if nv:
                name, unit, value = nv
                out.sensors[name] = ArgValue(value, unit, "ma", f, ln)
        elif kw == "b_arg:":
            ctx.error("b_arg: line outside the <start:b_arg> ... <end:b_arg> block", f, ln)
        else:
            ctx.warn(f"text outside the tagged blocks ignored: '{s[:40]}'", f, ln)
    if not header_seen:
        ctx.error(f"empty file: expected 'behavior_name={behavior}'", f)
    if block is not None:
        ctx.error(f"<start:{block}> is never closed with <end:{block}>", f)
    return out


def _waypoint_line(tokens, f, ln, ctx, out: list[Waypoint]):
    if len(tokens) < 2:
        ctx.error(f"waypoint line needs longitude and latitude (DDMM.MMMM), found "
                  f"'{' '.join(tokens)}'", f, ln)
        return
    lon, lat = _parse_number(tokens[0]), _parse_number(tokens[1])
    if lon is None or lat is None:
        ctx.error(f"waypoint line '{' '.join(tokens[:2])}' is not two numbers "
                  "(longitude first, then latitude, signed DDMM.MMMM)", f, ln)
        return
    for v, tok in ((lon, tokens[0]), (lat, tokens[1])):
        if not math.isfinite(v):
            ctx.error(_overflow(tok), f, ln)
            return
    for v, kind in ((lon, "longitude"), (lat, "latitude")):
        p = check_ddmm(v, kind)
        if p:
            ctx.error(p, f, ln)
            return
    out.append(Waypoint(lon, lat, 2, f, ln))


def _find_case_insensitive(directory: Path, name: str) -> Path | None:
    if not directory.is_dir():
        return None
    p = directory / name
    if p.is_file():
        return p
    low = name.lower()
    for q in directory.iterdir():
        if q.name.lower() == low and q.is_file():
            return q
    return None


# --------------------------------------------------------------------------------------------
# .mi files (spec 4)

@dataclass
class _RawBehavior:
    name: str
    index: int
    line: int
    args: dict[str, ArgValue] = field(default_factory=dict)


def _parse_mi_lines(path: Path, ctx: _Ctx, *, allow_config: bool):
    """Return (behaviors, sensors, glider_name, installed) from one .mi-grammar file."""
    f = str(path)
    behaviors: list[_RawBehavior] = []
    sensors: dict[str, ArgValue] = {}
    glider_name = None
    installed: list[str] = []
    origin = "autoexec" if allow_config else "mi"
    for ln, _raw, text in _read_lines(path, ctx):
        tokens = text.split()
        if not tokens:
            continue
        tokens = _split_keyword(tokens, f, ln, ctx)
        kw = tokens[0].lower()
        if kw == "behavior:":
            if len(tokens) < 2:
                ctx.error("behavior: line without a behavior name", f, ln)
                continue
            name = tokens[1].lower()
            if len(tokens) > 2:
                ctx.value_error(f"unexpected text after the behavior name: "
                                 f"'{' '.join(tokens[2:])}'", f, ln, name)
            behaviors.append(_RawBehavior(name, len(behaviors) + 1, ln))
        elif kw == "b_arg:":
            nv = _name_value(tokens[1:], f, ln, ctx, "b_arg")
            if not behaviors:
                ctx.error("b_arg: before any behavior: line", f, ln, nv[0] if nv else None)
                continue
            if nv:
                name, unit, value = nv
                b = behaviors[-1]
                if name in b.args:
                    ctx.warn(f"b_arg given twice in behavior {b.name}; line {ln} wins over "
                             f"line {b.args[name].line}", f, ln, name)
                b.args[name] = ArgValue(value, unit, origin, f, ln)
        elif kw == "sensor:":
            nv = _name_value(tokens[1:], f, ln, ctx, "sensor")
            if nv:
                name, unit, value = nv
                sensors[name] = ArgValue(value, unit, origin, f, ln)
        elif kw == "name" and len(tokens) >= 2:
            if not allow_config:
                ctx.warn("'name' lines belong in autoexec.mi", f, ln)
            glider_name = tokens[1]
        elif kw == "installed" and len(tokens) >= 2:
            if not allow_config:
                ctx.warn("'installed' lines belong in autoexec.mi", f, ln)
            installed.append(tokens[1].lower())
        else:
            ctx.error(f"unknown statement '{tokens[0]}' (expected behavior:, b_arg: or "
                      "sensor:)", f, ln)
    return behaviors, sensors, glider_name, installed


def _reference(ctx: _Ctx, mission: "Mission", name: str, av: ArgValue) -> str | None:
    """The u_mission_param_* a value >= 1,000,000 refers to, or None for a plain number
    (spec 7, 8.2). References exist in a profile that has the parameters (bsd) or, in one
    that does not (twr-10.5), when the mission defines the parameter itself; otherwise the
    value is a number (release 10.5 stock missions write when_secs 8640000, max_wpt_distance
    5e9)."""
    f, ln = av.file, av.line
    try:
        ref = D.deref_name(av.value)
    except ValueError as e:
        if not ctx.profile.mission_params:
            return None
        hint = ""
        if name.startswith(("wpt_x", "wpt_y")):
            # a UTM northing north of ~9 N is >= 1e6 too: the language cannot say it
            hint = ("; a UTM coordinate this large cannot be written as a literal (values "
                    ">= 1,000,000 are references): set it in a u_mission_param "
                    "(sensor: u_mission_param_a(X) ...) and give its reference, e.g. "
                    "1000000, to goto_wpt")
        ctx.error(str(e) + hint, f, ln, name)
        return None
    if ctx.profile.mission_params or ref in mission.sensors:
        return ref
    ctx.info(f"{av.value:.10g} would refer to {ref}, but profile {ctx.profile.name} has no "
             f"u_mission_param sensors and the mission does not set {ref}: read as the number "
             f"{av.value:.10g} (use profile bsd, or set the sensor)", f, ln, name)
    return None


def _check_value(ctx, name: str, av: ArgValue, adef: D.ArgDef, behavior: str,
                 mission: "Mission") -> ArgValue:
    """Range/code checks of one b_arg; returns the (possibly rounded) value."""
    f, ln = av.file, av.line
    if av.value >= D.DEREF_BASE and av.origin != "default":
        ref = _reference(ctx, mission, name, av)
        if ref is not None:
            return replace(av, ref=ref)      # resolved every cycle; range checks do not apply
    v = _check_range(ctx, av.value, adef, behavior, f, ln, name)
    if v != av.value:
        av = ArgValue(v, av.unit, av.origin, f, ln)
    if adef.unit == "dtime":
        bad = dtime_problem(v)
        if bad:
            ctx.error(bad, f, ln, name)
    if av.origin not in ("default", "masterdata"):
        _check_unit_label(ctx, av, adef.unit, name)
        _check_hint(ctx, av, adef, name, mission)
    return av


def dtime_problem(v: float) -> str | None:
    """Why a ``dtime`` value (when_utc_timestamp) is not a date, or None. Masterdata release
    10.5 line 6347: "date/time to activate, represented as: yymmddhhmm", years from
    u_mission_year_base (spec 10.1 code 13); < 0 is off (the default -1)."""
    if v < 0:
        return None
    if v != round(v) or v >= 1e10:
        return f"{v:.10g} is not a yymmddhhmm date/time (10 digits at most, whole)"
    c = int(v)
    mi, hh, dd, mo = c % 100, c // 100 % 100, c // 10_000 % 100, c // 1_000_000 % 100
    days = calendar.monthrange(2000 + c // 100_000_000, mo)[1] if 1 <= mo <= 12 else 0
    if not (1 <= mo <= 12 and 1 <= dd <= days and hh < 24 and mi < 60):
        return (f"{c:010d} is not a yymmddhhmm date/time (month {mo:02d}, day {dd:02d}, "
                f"{hh:02d}:{mi:02d})")
    return None


# Unit labels a pilot writes, as (dimension, factor to the glider's base unit of it). Labels
# not listed (X, nodim, enum, bool, lat, lon, ...) say nothing checkable.
_UNITS = {
    **dict.fromkeys(("m", "meter", "meters", "metre", "metres"), ("length", 1.0)),
    **dict.fromkeys(("cm",), ("length", 0.01)),
    **dict.fromkeys(("km",), ("length", 1000.0)),
    **dict.fromkeys(("ft", "feet", "foot"), ("length", 0.3048)),
    **dict.fromkeys(("in", "inch", "inches"), ("length", 0.0254)),
    **dict.fromkeys(("s", "sec", "secs", "second", "seconds"), ("time", 1.0)),
    **dict.fromkeys(("min", "mins", "minute", "minutes"), ("time", 60.0)),
    **dict.fromkeys(("h", "hr", "hrs", "hour", "hours"), ("time", 3600.0)),
    **dict.fromkeys(("rad", "radian", "radians"), ("angle", 1.0)),
    **dict.fromkeys(("deg", "degree", "degrees"), ("angle", math.pi / 180.0)),
    **dict.fromkeys(("m/s",), ("speed", 1.0)),
    **dict.fromkeys(("cm/s",), ("speed", 0.01)),
    **dict.fromkeys(("knot", "knots", "kt", "kn"), ("speed", 1852.0 / 3600.0)),
    **dict.fromkeys(("cc", "ml"), ("volume", 1.0)),
    **dict.fromkeys(("l", "liter", "litre"), ("volume", 1000.0)),
}


def _check_unit_label(ctx: _Ctx, av: ArgValue, table_unit: str, name: str) -> None:
    """A unit label that contradicts the table's unit (``d_target_depth(ft) 36``). The
    firmware matches names alone and reads every value in the table's unit, whatever the
    label says (spec 3.5: "Units are documentation only"; a stock file writes (s) where
    masterdata says (sec)), so it would fly 36 m. augdrake does the same and does not
    convert (a mission must fly here as on the glider), but a label naming another unit is
    a pilot's mistake about the value, so it is refused (a warning with --lenient), with
    the value in the table's unit when the two are convertible."""
    got, want = _UNITS.get(av.unit.lower()), _UNITS.get(table_unit.lower())
    if got is None or want is None or got == want:
        return
    reads = f"the glider reads {av.value:g} as {av.value:g} {table_unit} (spec 3.5: unit labels "
    reads += "are documentation, values are in the table's unit)"
    if got[0] == want[0]:
        conv = av.value * got[1] / want[1]
        fix = f"; {av.value:g} {av.unit} is {conv:.6g} {table_unit}: write {conv:.6g}"
    else:
        fix = f"; {av.unit} is not a {want[0]}"
    ctx.value_error(f"unit label '({av.unit})' is not {name}'s unit ({table_unit}): {reads}"
                    f"{fix}", av.file, av.line, name)


def _check_hint(ctx: _Ctx, av: ArgValue, adef: D.ArgDef, name: str, mission) -> None:
    """Outside the vendor editor's range hint ("#! min = 3.0; max = 1000.0" in masterdata):
    the firmware takes the value (the hint is a comment, spec 3.2), so a note naming the
    masterdata line; augdrake's own limits (adef.lo/hi) are the errors."""
    lo, hi = adef.hint_lo, adef.hint_hi
    v = av.value
    if (lo is None or v >= lo) and (hi is None or v <= hi):
        return
    src = (f"{Path(mission.masterdata).name} line {adef.line}" if mission.masterdata
           else f"masterdata line {adef.line}")
    rng = (f"{lo:g} .. {hi:g}" if lo is not None and hi is not None
           else f"min {lo:g}" if lo is not None else f"max {hi:g}")
    ctx.info(f"{v:g} {adef.unit} is outside the range the vendor's mission editor allows "
             f"({rng}, {src}); the firmware accepts it", av.file, av.line, name)


def _check_range(ctx, v: float, adef: D.ArgDef, behavior: str, f, ln, name: str,
                 via: str = "") -> float:
    """Whole-number, code and range checks of one value (a literal, or the value a
    u_mission_param reference resolves to: ``via`` says which argument refers to it);
    returns the value rounded where the argument is whole."""
    if adef.integral and v != round(v):
        ctx.warn(f"value {v:g}{via} should be a whole number ({adef.unit}); using "
                 f"{int(round(v))}", f, ln, name)
        v = float(int(round(v)))
    if adef.choices is not None and int(v) not in adef.choices:
        ctx.value_error(f"{v:g}{via} is not an allowed code for {behavior} in profile "
                        f"{ctx.profile.name} (allowed: "
                        f"{' '.join(str(c) for c in adef.choices)})", f, ln, name)
    if adef.lo is not None and v < adef.lo:
        ctx.error(f"{v:g}{via} is below the minimum {adef.lo:g} {adef.unit}", f, ln, name)
    if adef.hi is not None and v > adef.hi:
        ctx.error(f"{v:g}{via} is above the maximum {adef.hi:g} {adef.unit}", f, ln, name)
    return v


def _check_references(ctx: _Ctx, mission: Mission) -> None:
    """A u_mission_param the mission itself sets is checked like the literal it stands for
    (spec 7: "the value is used exactly as a literal would be"), at the sensor line that sets
    it, once every file is read (a later .ma sensor line wins, spec 4.2). A backseat's value
    arrives at run time and is checked there (engine)."""
    for b in mission.behaviors:
        table = ctx.profile.behaviors[b.name]
        resolved = {}
        for name, av in b.args.items():
            sv = mission.sensors.get(av.ref) if av.ref else None
            if sv is None:
                continue
            via = f" ({av.ref}, which {b.instance} {name} refers to)"
            resolved[name] = (_check_range(ctx, sv.value, table[name], b.name, sv.file,
                                           sv.line, av.ref, via), sv, via)
        if b.name == "goto_wpt" and ("wpt_x" in resolved or "wpt_y" in resolved):
            _check_resolved_goto_wpt(ctx, b, resolved)


def _check_resolved_goto_wpt(ctx: _Ctx, b: BehaviorSpec, resolved: dict) -> None:
    def value(k):
        return resolved[k][0] if k in resolved else b.args[k].value

    def where(k):
        if k in resolved:
            sv = resolved[k][1]
            return sv.file, sv.line, b.args[k].ref, resolved[k][2]
        av = b.args[k]
        return av.file or b.file, av.line or b.line, k, ""

    def known(k):       # None: a reference the mission does not set (a backseat will)
        return resolved[k][0] if k in resolved else (None if b.args[k].ref else
                                                     b.args[k].value)

    units, zd, zc = known("wpt_units"), known("utm_zd"), known("utm_zc")
    if units is None or (units == 1 and (zd is None or zc is None)):
        return          # what the units are is known only in flight: checked there (engine)
    w = Waypoint(value("wpt_x"), value("wpt_y"), int(units), utm_zd=int(zd or 0),
                 utm_zc=int(zc or 0))
    for k in ("wpt_x", "wpt_y"):
        problem = waypoint_problem(w, "x" if k == "wpt_x" else "y")
        if problem:
            f, ln, name, via = where(k)
            ctx.error(problem + via, f, ln, name)
            return


def waypoint_problem(w: Waypoint, axis: str | None = None) -> str | None:
    """Why a goto target cannot be flown to, or None: lat/lon in signed DDMM within +-90 /
    +-180 degrees (spec 6.1), UTM inside a zone (spec 6.3), LMC metres finite. ``axis`` "x"
    or "y" checks one coordinate. The engine asks this of a target a backseat moves."""
    if w.units not in (0, 1, 2):
        return f"wpt_units {w.units} is not 0 (LMC), 1 (UTM) or 2 (lat/lon)"
    axes = ("x", "y") if axis is None else (axis,)
    for a in axes:
        v = w.x if a == "x" else w.y
        if not math.isfinite(v):
            return f"{v} is not a finite coordinate"
        if w.units == 2:
            p = check_ddmm(v, "longitude" if a == "x" else "latitude")
            if p:
                return p
        elif w.units == 1:
            lo, hi = (100_000.0, 900_000.0) if a == "x" else (0.0, 10_000_000.0)
            if not lo <= v <= hi:
                return (f"UTM {'easting' if a == 'x' else 'northing'} {v:g} m is outside a "
                        f"zone ({lo:,.0f}-{hi:,.0f} m)")
        elif abs(v) > _LMC_LIMIT_M:
            return f"LMC {a} {v:g} m is farther than {_LMC_LIMIT_M:g} m from the origin"
    if w.units == 1 and axis is None:
        return check_utm(w.utm_zd, w.utm_zc)
    return None


# An LMC target beyond this is not on Earth (half the equator); a bound keeps the geodesy finite.
_LMC_LIMIT_M = 2.0e7


def _default_mafiles(mi: Path) -> Path:
    for cand in (mi.parent.parent / "mafiles", mi.parent / "mafiles"):
        if cand.is_dir():
            return cand
    return mi.parent.parent / "mafiles"


def _default_autoexec(mi: Path) -> Path | None:
    return _find_case_insensitive(mi.parent.parent / "config", "autoexec.mi")


def _load_masterdata(path: Path, ctx: _Ctx, mission: Mission) -> None:
    """A firmware's own masterdata file, read exactly as the vendor ships it
    (masterdata.read_masterdata): its table replaces the profile's (same overlay, same
    language switches), so a mission is checked and flown against that firmware (spec 8.1)."""
    try:
        md = read_masterdata(path)
    except OSError as e:
        ctx.error(f"masterdata file cannot be read ({e.strerror or e})", str(path))
        return
    for ln, msg in md.problems:
        ctx.info(msg, str(path), ln)
    if not md.sensors and not md.behaviors:
        ctx.error("no sensor: or behavior: definitions: not a masterdata file", str(path))
        return
    base = ctx.profile
    ctx.profile = D.build_profile(base.name, md.as_dict(),
                                  f"the masterdata table {path.name}", keep=False)
    for name, ln in md.behavior_lines.items():
        if name not in D.SIMULATED:
            ctx.info(f"masterdata behavior '{name}' is not simulated (parsed, never "
                     "commands)", str(path), ln)
    mission.profile = ctx.profile
    mission.masterdata = str(path)


def parse_mission(path, mafiles=None, autoexec=None, *, strict: bool = False,
                  lenient: bool = False, masterdata=None, profile: str = "twr-10.5") -> Mission:
    """Parse and lint a mission; every problem becomes a Diagnostic (nothing raised for bad
    content; a missing .mi file is an InputError), errors and warnings in line order.
    ``profile``: firmware profile (spec 8.2) whose table names are checked against;
    ``masterdata``: a vendor masterdata file that replaces the profile's table. ``strict``:
    names not in the table are errors (else warnings); ``lenient``: disallowed codes and
    stray tokens are warnings (else errors)."""
    path = Path(path)
    if not path.is_file():
        raise InputError("mission file not found", file=str(path))
    try:
        prof = D.get_profile(profile)
    except ValueError as e:
        raise InputError(str(e), field="profile") from None
    ctx = _Ctx(strict, lenient, prof)
    mafiles = Path(mafiles) if mafiles else _default_mafiles(path)
    if autoexec is None:
        autoexec = _default_autoexec(path)
    mission = Mission(str(path), mafiles=str(mafiles), profile=prof)
    if masterdata is not None:
        _load_masterdata(Path(masterdata), ctx, mission)

    # sensor layers: defaults (implicit) < autoexec < .mi < .ma
    if autoexec:
        autoexec = Path(autoexec)
        if not autoexec.is_file():
            ctx.error("autoexec file not found", str(autoexec))
        else:
            ab, asens, gname, inst = _parse_mi_lines(autoexec, ctx, allow_config=True)
            if ab:
                ctx.warn("behaviors in autoexec.mi are ignored", str(autoexec), ab[0].line)
            mission.sensors.update(asens)
            mission.glider_name, mission.installed = gname, inst
            mission.autoexec = str(autoexec)
    raw_behaviors, mi_sensors, _g, _i = _parse_mi_lines(path, ctx, allow_config=False)
    mission.sensors.update(mi_sensors)

    for rb in raw_behaviors:
        spec = _resolve_behavior(rb, path, mafiles, ctx, mission)
        if spec is not None:
            mission.behaviors.append(spec)

    table = ctx.profile.sensors
    for name, av in mission.sensors.items():
        sd = table.get(name)
        if sd is None:
            ctx.not_in_table("sensor", av.file, av.line, name,
                             "; created as a user sensor" + _did_you_mean(name, table))
        else:
            if not sd.firmware:
                ctx.not_in_table("sensor", av.file, av.line, name, " (augdrake models it)")
            _check_unit_label(ctx, av, sd.unit, name)

    if not raw_behaviors:
        # a loadmission file (GliderDOS 'loadmission'): sensor lines only
        ctx.info(f"loadmission file: no behaviors; sets {len(mission.sensors)} sensor(s)",
                 str(path))
    elif not any(b.name == "abend" for b in raw_behaviors):
        ctx.warn("mission has no abend behavior: it will abort at start with "
                 "MS_ABORT_NO_ABEND_BEHAVIOR (31)", str(path))
    elif raw_behaviors[0].name != "abend":
        ctx.warn("abend is not the first behavior (it should have the highest priority)",
                 str(path), raw_behaviors[0].line)
    _check_references(ctx, mission)
    _altimeter_checks(ctx, mission)
    mission.diagnostics = _in_line_order(ctx.diags)
    return mission


def _in_line_order(diags: list[Diagnostic]) -> list[Diagnostic]:
    """Files in the order they were first reported, lines in order within each file (a
    problem of a whole file after its line problems); stable otherwise."""
    rank: dict = {}
    for d in diags:
        rank.setdefault(d.file, len(rank))
    return sorted(diags, key=lambda d: (rank[d.file], d.line is None, d.line or 0))


def _altimeter_checks(ctx: _Ctx, mission: Mission) -> None:
    """Altitude targets the firmware's altimeter rule can never act on
    (augdrake.slocum.altimeter.mission_warnings)."""
    from .altimeter import mission_warnings
    for message, file, line, field in mission_warnings(mission):
        ctx.warn(message, file, line, field)


def _resolve_behavior(rb: _RawBehavior, mi: Path, mafiles: Path, ctx: _Ctx,
                      mission: Mission) -> BehaviorSpec | None:
    f = str(mi)
    table = ctx.profile.behaviors.get(rb.name)
    if table is None:
        known = ", ".join(sorted(ctx.profile.behaviors))
        ctx.error(f"unknown behavior '{rb.name}' (known: {known})", f, rb.line, rb.name)
        return None
    if rb.name not in ctx.profile.firmware_behaviors:
        ctx.not_in_table(f"behavior {rb.name}", f, rb.line, rb.name)
    spec = BehaviorSpec(rb.name, rb.index, f, rb.line)
    # defaults (the profile's table: masterdata under augdrake's overlay), then .mi
    md = mission.masterdata
    args = {k: ArgValue(a.default, a.unit, "masterdata", md, a.line) if md and a.line
            else ArgValue(a.default, a.unit, "default") for k, a in table.items()}
    for name, av in rb.args.items():
        if _arg_known(ctx, rb.name, table, name, av):
            args[name] = av
    # args_from_file
    afv = rb.args.get("args_from_file")
    if afv is not None and "args_from_file" in table and afv.value >= 0:
        n = afv.value
        if n != round(n) or n > 99:
            ctx.error(f"args_from_file must be a whole number 0..99, not {n:g}", afv.file,
                      afv.line, "args_from_file")
        else:
            fname = D.ma_filename(rb.name, int(round(n)))
            p = _find_case_insensitive(mafiles, fname)
            if p is None:
                msg = (f"{rb.name} needs argument file {fname}, not found in {mafiles}")
                if fname in D.GENERATED_MA:
                    spec.generated_ma = fname
                    ctx.warn(f"{msg}: {D.GENERATED_MA[fname]}, so the mission flies only "
                             "after that", afv.file, afv.line, "args_from_file")
                elif rb.name in D.MA_OPTIONAL:
                    ctx.warn(msg, afv.file, afv.line, "args_from_file")
                else:
                    ctx.error(msg, afv.file, afv.line, "args_from_file")
            else:
                spec.ma_file = str(p)
                ma = parse_ma(p, rb.name, ctx)
                for name, av in ma.args.items():
                    if not _arg_known(ctx, rb.name, table, name, av):
                        continue
                    if name == "args_from_file":
                        ctx.warn("args_from_file inside a .ma file is ignored", av.file,
                                 av.line, name)
                        continue
                    old = rb.args.get(name)
                    if old is not None and old.value != av.value:
                        ctx.info(f"mission value {old.value:g} ({Path(old.file).name}:"
                                 f"{old.line}) overridden by argument file value "
                                 f"{av.value:g}", av.file, av.line, name)
                    args[name] = av
                mission.sensors.update(ma.sensors)
                if ma.has_waypoint_block:
                    spec.waypoints = ma.waypoints
                    _check_num_waypoints(ctx, args, len(ma.waypoints), p, rb)
                elif rb.name == "goto_list":
                    ctx.error("goto_list argument file has no <start:waypoints> block", str(p))
    elif afv is not None and "args_from_file" not in table:
        pass  # already reported as unknown argument
    for name in list(args):
        args[name] = _check_value(ctx, name, args[name], table[name], rb.name, mission)
    spec.args = args
    if rb.name == "goto_list" and spec.generated_ma is None:
        _goto_list_checks(ctx, spec, rb, f)
    elif rb.name == "yo":
        _yo_checks(ctx, args, f, rb)
    elif rb.name == "set_heading":
        hv = args["heading_value"]
        if hv.value == 1000.0:
            ctx.error("set_heading needs a heading_value (1000 means 'not set')", f, rb.line,
                      "heading_value")
    elif rb.name == "goto_wpt":
        if int(args["wpt_units"].value) == 1:
            xa, ya = args["wpt_x"], args["wpt_y"]
            if xa.ref is None and ya.ref is None:
                _check_utm_waypoint(ctx, args, xa, ya, f, rb, "wpt_x")
            else:
                _check_utm_zone(ctx, args, f, rb)
        else:
            w = Waypoint(args["wpt_x"].value, args["wpt_y"].value, int(args["wpt_units"].value))
            for k, axis in (("wpt_x", "x"), ("wpt_y", "y")):
                av = args[k]
                p = None if av.ref else waypoint_problem(w, axis)
                if p:
                    ctx.error(p, av.file or f, av.line or rb.line, k)
    for prefix in ("", "d_", "c_"):
        ub = args.get(prefix + "use_bpump")
        if ub is not None and ub.value == 0 and ub.origin != "default":
            # augdrake's limitation, not the mission's fault: a note, not a warning
            ctx.info("autoballast (use_bpump 0) is not implemented; flying it as absolute "
                     "(mode 2) with the bpump_value", ub.file, ub.line, prefix + "use_bpump")
    return spec


def _yo_checks(ctx: _Ctx, args: dict, f: str, rb: _RawBehavior) -> None:
    """A dive target not below the climb target: spec 11.5, the dive half ends when m_depth >=
    d_target_depth and the climb half when m_depth <= c_target_depth, so each half ends as soon
    as it starts and the yo inflects in place, never diving (d_target_depth -11: 437
    inflections in 30 min at 0.1 m, issue 23). The firmware flies it; a warning."""
    d, c = args["d_target_depth"], args["c_target_depth"]
    if d.ref or c.ref or d.value > c.value:
        return
    av = d if d.origin != "default" else c
    where = " (above the surface)" if d.value < 0 else ""
    ctx.warn(f"the dive target d_target_depth {d.value:g} m{where} is not deeper than the climb "
             f"target c_target_depth {c.value:g} m: every dive and climb ends as it starts "
             "(spec 11.5), so the yo inflects in place without diving",
             av.file or f, av.line or rb.line, "d_target_depth" if av is d else "c_target_depth")


def _arg_known(ctx: _Ctx, behavior: str, table: dict, name: str, av: ArgValue) -> bool:
    """Whether a given b_arg is used. Not in the firmware's table: a warning (error when
    strict); an argument augdrake alone defines is still used, an unknown one ignored."""
    adef = table.get(name)
    if adef is None:
        ctx.not_in_table(f"{behavior} argument", av.file, av.line, name,
                         ": ignored" + _did_you_mean(name, table))
        return False
    if not adef.firmware:
        ctx.not_in_table(f"{behavior} argument", av.file, av.line, name,
                         " (augdrake uses it)")
    return True


def _did_you_mean(name: str, table) -> str:
    close = difflib.get_close_matches(name, list(table), n=1, cutoff=0.85)
    return f" (did you mean {close[0]}?)" if close else ""


def _check_utm_zone(ctx, args, f, rb) -> bool:
    zd, zc = args["utm_zd"], args["utm_zc"]
    bad = check_utm(zd.value, zc.value)
    if bad:
        av = zc if "utm_zc" in bad else zd
        ctx.error(bad, av.file or f, av.line or rb.line, "utm_zc" if av is zc else "utm_zd")
        return False
    return True


def _check_utm_waypoint(ctx, args, xa, ya, f, rb, field_name) -> bool:
    """A UTM waypoint (spec 6.3, wpt_units 1): a real zone and band, an easting inside a zone
    and a position that falls in the named band. True when usable."""
    if not _check_utm_zone(ctx, args, f, rb):
        return False
    e, n = xa.value, ya.value
    if not (100_000.0 <= e <= 900_000.0 and 0.0 <= n <= 10_000_000.0):
        ctx.error(f"UTM easting {e:g} / northing {n:g} m is outside a zone (easting "
                  "100,000-900,000 m, northing 0-10,000,000 m)", xa.file or f,
                  xa.line or rb.line, field_name)
        return False
    zd, zc = int(args["utm_zd"].value), int(args["utm_zc"].value)
    letter = utm_band_letter(zc)
    lat, _ = utm_to_latlon(zd, zc, e, n)
    lo, hi = utm_band_latitudes(letter)
    if not lo - 0.5 <= lat <= hi + 0.5:
        ctx.warn(f"UTM waypoint ({e:g} E, {n:g} N) in zone {zd}{letter} lies at latitude "
                 f"{lat:.3f}, outside band {letter} ({lo:g} to {hi:g}): check utm_zc",
                 xa.file or f, xa.line or rb.line, field_name)
    return True


def _check_num_waypoints(ctx, args, count, p, rb):
    nw = args.get("num_waypoints")
    if count == 0:
        ctx.error("goto_list has no waypoints (all waypoint lines missing or commented out)",
                  str(p))
    elif nw is not None and nw.origin != "default" and int(round(nw.value)) != count:
        ctx.warn(f"num_waypoints says {nw.value:g} but the file lists {count} waypoints; "
                 f"using the {count} listed", nw.file, nw.line, "num_waypoints")


def _goto_list_checks(ctx, spec: BehaviorSpec, rb: _RawBehavior, f: str):
    args = spec.args
    nl = args["num_legs_to_run"].value
    if nl == 0 or nl < -2:
        av = args["num_legs_to_run"]
        ctx.error(f"num_legs_to_run {nl:g} is illegal (1..N legs, -1 loop, -2 once through)",
                  av.file or f, av.line or rb.line, "num_legs_to_run")
    if spec.ma_file is None:
        # inline waypoints (spec 6.3)
        nw = int(round(args["num_waypoints"].value))
        if nw > 8:
            ctx.error(f"at most 8 inline waypoints, num_waypoints is {nw}",
                      args["num_waypoints"].file, args["num_waypoints"].line, "num_waypoints")
            nw = 8
        for n in range(nw):
            xa, ya, ua = args[f"wpt_x_{n}"], args[f"wpt_y_{n}"], args[f"wpt_units_{n}"]
            if xa.origin == "default" or ya.origin == "default":
                ctx.error(f"num_waypoints is {nw} but wpt_x_{n}/wpt_y_{n} are not given", f,
                          rb.line, f"wpt_x_{n}")
                continue
            units = int(ua.value)
            if xa.ref is not None or ya.ref is not None:
                ctx.error(f"inline goto_list waypoints are read once, at load: wpt_x_{n}/"
                          f"wpt_y_{n} cannot be u_mission_param references (goto_wpt resolves "
                          "them every cycle)", xa.file or f, xa.line or rb.line, f"wpt_x_{n}")
                continue
            if ua.origin == "default" and (abs(xa.value) > 1000 or abs(ya.value) > 1000):
                ctx.warn(f"wpt_units_{n} not given, so wpt_x_{n}/wpt_y_{n} are LMC metres "
                         f"({xa.value:g}, {ya.value:g}); these look like DDMM lat/lon - add "
                         f"'b_arg: wpt_units_{n}(enum) 2' if so", xa.file, xa.line,
                         f"wpt_units_{n}")
            if units == 1:
                if not _check_utm_waypoint(ctx, args, xa, ya, f, rb, f"wpt_x_{n}"):
                    continue
                spec.waypoints.append(Waypoint(xa.value, ya.value, 1, xa.file, xa.line,
                                               int(args["utm_zd"].value),
                                               int(args["utm_zc"].value)))
                continue
            bad = waypoint_problem(Waypoint(xa.value, ya.value, units))
            if bad:
                ctx.error(bad, xa.file, xa.line, f"wpt_x_{n}")
                continue
            spec.waypoints.append(Waypoint(xa.value, ya.value, units, xa.file, xa.line))
        if nw == 0 or not spec.waypoints:
            ctx.error("goto_list has no waypoints (give args_from_file or num_waypoints with "
                      "wpt_x_N/wpt_y_N)", f, rb.line, "num_waypoints")
        for n in range(nw, 8):
            if args[f"wpt_x_{n}"].origin != "default":
                ctx.warn(f"wpt_x_{n} given but num_waypoints is {nw}: ignored",
                         args[f"wpt_x_{n}"].file, args[f"wpt_x_{n}"].line, f"wpt_x_{n}")
    else:
        for n in range(8):
            if args[f"wpt_x_{n}"].origin == "mi":
                ctx.warn("inline waypoints are replaced by the argument file's list",
                         args[f"wpt_x_{n}"].file, args[f"wpt_x_{n}"].line, f"wpt_x_{n}")
                break
    iw = int(args["initial_wpt"].value)
    if iw >= max(1, len(spec.waypoints)) or iw < -2:
        av = args["initial_wpt"]
        ctx.error(f"initial_wpt {iw} is outside 0..{len(spec.waypoints) - 1} (or -1 next, -2 "
                  "closest)", av.file or f, av.line or rb.line, "initial_wpt")


def load_mission(path, mafiles=None, autoexec=None, *, strict: bool = False,
                 masterdata=None, profile: str = "twr-10.5") -> Mission:
    """Parse a mission for flying: raise the first error as an InputError."""
    m = parse_mission(path, mafiles, autoexec, strict=strict, masterdata=masterdata,
                      profile=profile)
    m.raise_errors()
    return m
