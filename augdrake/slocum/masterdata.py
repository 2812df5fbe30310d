"""Reader for the vendor's ``masterdata`` file exactly as a firmware release ships it.

The file is the firmware's list of every sensor and every behavior's b_args with default and
unit (spec 2, 8.1). It is not .mi grammar: the release-10.5 file wraps its text in C comments
(``/*`` and ``*/`` on lines of their own), has a ``#define MASTERDATA_SN`` line and an ``END``
line before the closing ``*/``, and carries the vendor's typos (release 10.5 line 3749
``sci_ocr507R_channel3(nodim)  0 0``: a second value; line 5275
``c_svs603_num_fields_to_send(nodim)12``: the value glued to the units). A masterdata line the
firmware compiles is one a glider accepts, so this reader keeps every definition it can read
and reports only what it had to repair or skip.

The same reader serves ``--masterdata FILE`` (mission check, scenarios) and the generator
``tools/derive_r105_tables.py`` that writes the shipped table ``data/twr-10.5.json``.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path

_NAME_UNIT_RE = re.compile(r"^([A-Za-z_][A-Za-z0-9_]*)(?:\(([^)]*)\))?(.*)$")
_NUM_RE = re.compile(r"^[+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?$")
# editor hint of an explicit code list: "#! choices=start_when([0, 1, 2, 4])"
_CHOICES_RE = re.compile(r"choices\s*=\s*\w*\s*\(\s*\[([-\d,\s]+)\]\s*\)")
_SN_RE = re.compile(r"^#define\s+MASTERDATA_SN\s+(\d+)")
# editor hint of a numeric range: "#! min = 3.0; max = 1000.0" (symbolic bounds such as
# "min = minPitch" are the editor's own variables and are not read)
_HINT_RE = re.compile(r"\b(min|max)\s*=\s*([+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?)(?![\w.])")
_DOC_LEN = 100


@dataclass(frozen=True)
class Entry:
    """One ``sensor:`` or ``b_arg:`` definition."""
    default: float
    unit: str
    line: int
    doc: str = ""
    choices: tuple[int, ...] | None = None
    # the editor's range hint ("#! min = ..; max = .."): what the vendor's mission editor
    # lets a pilot enter; a comment, so the firmware itself accepts values outside it (spec 3.2)
    hint_min: float | None = None
    hint_max: float | None = None

    def as_dict(self) -> dict:
        d = {"default": self.default, "unit": self.unit, "line": self.line}
        if self.doc:
            d["doc"] = self.doc
        if self.choices is not None:
            d["choices"] = list(self.choices)
        if self.hint_min is not None:
            d["min"] = self.hint_min
        if self.hint_max is not None:
            d["max"] = self.hint_max
        return d


@dataclass
class Masterdata:
    source: str
    serial: int | None = None
    sensors: dict[str, Entry] = field(default_factory=dict)
    behaviors: dict[str, dict[str, Entry]] = field(default_factory=dict)
    behavior_lines: dict[str, int] = field(default_factory=dict)
    # (line, message) for every line repaired or skipped; the file is still usable
    problems: list[tuple[int, str]] = field(default_factory=list)

    def as_dict(self) -> dict:
        return {
            "source": self.source,
            "masterdata_sn": self.serial,
            "behaviors": {b: {"line": self.behavior_lines[b],
                              "args": {k: e.as_dict() for k, e in args.items()}}
                          for b, args in self.behaviors.items()},
            "sensors": {k: e.as_dict() for k, e in self.sensors.items()},
        }


def _doc(comment: str, following: list[str]) -> str:
    """One-line doc: the line's own comment, or (when that is only an editor hint ``#!``) the
    first comment-only line below it."""
    text = comment.strip()
    if text.startswith("!") or not text:
        text = following[0].strip() if following else ""
        if text.startswith("!"):
            text = ""
    text = " ".join(text.split())
    return text[:_DOC_LEN]


def _value(rest: list[str], ln: int, problems) -> float | None:
    if not rest or not _NUM_RE.match(rest[0]):
        problems.append((ln, f"no numeric value ('{' '.join(rest)}'): definition skipped"))
        return None
    if len(rest) > 1:
        problems.append((ln, f"extra text after the value ignored: '{' '.join(rest[1:])}'"))
    return float(rest[0])


def read_masterdata(path) -> Masterdata:
    """Parse a vendor masterdata file. Raises OSError when it cannot be read."""
    path = Path(path)
    text = path.read_bytes().decode("latin-1")
    lines = [ln.rstrip("\r") for ln in text.split("\n")]
    md = Masterdata(source=path.name)
    block: dict[str, Entry] | None = None
    bname = None
    for i, line in enumerate(lines):
        ln = i + 1
        m = _SN_RE.match(line.strip())
        if m:
            md.serial = int(m.group(1))
            continue
        code, _, comment = line.partition("#")
        tokens = code.split()
        if not tokens or tokens[0] in ("/*", "*/", "END"):
            continue          # the C-comment wrapper and the end marker
        kw = tokens[0].lower()
        if kw == "behavior:":
            if len(tokens) < 2:
                md.problems.append((ln, "behavior: line without a name"))
                continue
            bname = tokens[1].lower()
            if bname in md.behaviors:
                md.problems.append((ln, f"behavior {bname} defined again; its b_args are "
                                        "added to the first block"))
            block = md.behaviors.setdefault(bname, {})
            md.behavior_lines.setdefault(bname, ln)
            continue
        if kw not in ("sensor:", "b_arg:") or len(tokens) < 2:
            md.problems.append((ln, f"line not understood, skipped: '{code.strip()[:40]}'"))
            continue
        nm = _NAME_UNIT_RE.match(tokens[1])
        if not nm:
            md.problems.append((ln, f"'{tokens[1]}' is not a name: definition skipped"))
            continue
        name, unit, glued = nm.group(1).lower(), nm.group(2) or "", nm.group(3)
        rest = ([glued] if glued else []) + tokens[2:]
        if glued:
            md.problems.append((ln, f"value glued to the units ('{tokens[1]}'), read as "
                                    f"{glued}"))
        value = _value(rest, ln, md.problems)
        if value is None:
            continue
        following = []
        for nxt in lines[i + 1:i + 3]:
            s = nxt.strip()
            if not s.startswith("#"):
                break
            following.append(s[1:])
        choices = None
        cm = _CHOICES_RE.search(comment)
        if cm:
            choices = tuple(int(c) for c in cm.group(1).replace(",", " ").split())
        hints = {}
        if comment.startswith("!"):
            hints = {k: float(v) for k, v in _HINT_RE.findall(comment)}
        entry = Entry(value, unit, ln, _doc(comment, following), choices,
                      hints.get("min"), hints.get("max"))
        target = md.sensors if kw == "sensor:" else block
        if target is None:
            md.problems.append((ln, "b_arg: before any behavior: line, skipped"))
            continue
        if name in target:
            md.problems.append((ln, f"{name} defined again (line {target[name].line}); the "
                                    "later definition wins"))
        target[name] = entry
    return md
