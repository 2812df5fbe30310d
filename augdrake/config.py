"""Strict YAML -> dataclass loading with file:line in every error.

One mechanism for every config the project reads (vehicles, scenarios, sweeps, simulator
settings): unknown keys, missing keys, wrong types and out-of-range values are rejected with
the file, line and dotted field path, before anything is simulated.

Field validation is declared on the dataclass with ``field(metadata=...)``:
``check(min=0.0)``, ``check(gt=0.0)``, ``check(choices=("a", "b"))``.
"""

from __future__ import annotations

import dataclasses
import math
import types
from pathlib import Path
from typing import Any, Literal, Union, get_args, get_origin, get_type_hints

import yaml

from .errors import InputError, read_input_text


class _Mapping(dict):
    """A dict that remembers the source line of itself and of each key."""

    line: int | None = None
    key_lines: dict


class _Sequence(list):
    line: int | None = None
    item_lines: list


# Deeper than any config of ours; a 20,000-deep nested list would otherwise end in Python's
# recursion limit instead of an error at its line.
MAX_NESTING = 64


class _LineLoader(yaml.SafeLoader):
    """SafeLoader that keeps lines, bounds nesting and reports every bad node at its line."""

    _depth = 0

    def compose_node(self, parent, index):
        self._depth += 1
        try:
            if self._depth > MAX_NESTING:
                mark = self.peek_event().start_mark
                raise InputError(f"nested deeper than {MAX_NESTING} levels", file=self.name,
                                 line=mark.line + 1)
            return super().compose_node(parent, index)
        finally:
            self._depth -= 1

    def construct_object(self, node, deep=False):
        try:
            return super().construct_object(node, deep=deep)
        except InputError:
            raise
        except (ValueError, TypeError, OverflowError, IndexError) as e:
            # e.g. ``!!int 1.5`` or an empty ``!!int``: the tag's constructor refuses the text.
            tag = node.tag.rsplit(":", 1)[-1]
            raise InputError(f"cannot read {node.value!r} as {tag}", file=self.name,
                             line=node.start_mark.line + 1) from None


# YAML 1.2 numbers: PyYAML implements YAML 1.1, where ``1.0e6`` and ``1e-3`` (no dot, or no
# sign in the exponent) are strings; every other YAML reader today, and our users, read them as
# numbers.
_LineLoader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    __import__("re").compile(r"^[-+]?(?:[0-9][0-9_]*)(?:\.[0-9_]*)?[eE][-+]?[0-9]+$"),
    list("-+0123456789"))


def _construct_mapping(loader, node):
    loader.flatten_mapping(node)
    out = _Mapping()
    out.line = node.start_mark.line + 1
    out.key_lines = {}
    for key_node, value_node in node.value:
        key = loader.construct_object(key_node, deep=True)
        try:
            hash(key)
        except TypeError:
            raise InputError("a key must be a plain value, not a list or mapping",
                             file=loader.name, line=key_node.start_mark.line + 1) from None
        if key in out:
            raise InputError(f"duplicate key '{key}'", file=loader.name,
                             line=key_node.start_mark.line + 1, field=str(key))
        out[key] = loader.construct_object(value_node, deep=True)
        out.key_lines[key] = key_node.start_mark.line + 1
    return out


def _construct_sequence(loader, node):
    out = _Sequence(loader.construct_object(n, deep=True) for n in node.value)
    out.line = node.start_mark.line + 1
    out.item_lines = [n.start_mark.line + 1 for n in node.value]
    return out


_LineLoader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, _construct_mapping)
_LineLoader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_SEQUENCE_TAG, _construct_sequence)


def load_yaml(path: str | Path) -> Any:
    """Parse a YAML file keeping line numbers; syntax errors become InputError."""
    path = Path(path)
    text = read_input_text(path)
    return loads_yaml(text, str(path))


def loads_yaml(text: str, name: str = "<string>") -> Any:
    loader = None
    try:
        loader = _LineLoader(text)
        loader.name = name
        return loader.get_single_data()
    except InputError:
        raise
    except yaml.MarkedYAMLError as e:
        line = e.problem_mark.line + 1 if e.problem_mark else None
        raise InputError(f"YAML syntax error: {e.problem}", file=name, line=line) from None
    except yaml.reader.ReaderError as e:
        # A control character (even in a comment): YAML forbids it anywhere in the stream.
        line = text.count("\n", 0, e.position) + 1
        raise InputError(f"YAML forbids the control character U+{e.character:04X}", file=name,
                         line=line) from None
    finally:
        if loader is not None:
            loader.dispose()


def check(*, min: float | None = None, max: float | None = None, gt: float | None = None,
          lt: float | None = None, choices: tuple | None = None, doc: str = "") -> dict:
    """Field metadata for validation (use as ``field(metadata=check(gt=0))``)."""
    return {"check": dict(min=min, max=max, gt=gt, lt=lt, choices=choices), "doc": doc}


def _type_name(tp) -> str:
    origin = get_origin(tp)
    if origin is Literal:
        return " | ".join(repr(a) for a in get_args(tp))
    if origin in (Union, types.UnionType):
        return " or ".join(_type_name(a) for a in get_args(tp))
    if origin in (list, tuple):
        return f"list of {_type_name(get_args(tp)[0])}" if get_args(tp) else "list"
    if dataclasses.is_dataclass(tp):
        return "mapping"
    return getattr(tp, "__name__", str(tp))


class _Ctx:
    def __init__(self, file: str | None):
        self.file = file

    def error(self, msg, line, path):
        raise InputError(msg, file=self.file, line=line, field=path or None)


def _convert(value, tp, ctx: _Ctx, line, path):
    origin = get_origin(tp)
    if tp is Any:
        return value
    if origin in (Union, types.UnionType):
        args = get_args(tp)
        if value is None and type(None) in args:
            return None
        last = None
        for a in args:
            if a is type(None):
                continue
            try:
                return _convert(value, a, ctx, line, path)
            except InputError as e:
                last = e
        if len([a for a in args if a is not type(None)]) == 1 and last is not None:
            raise last
        ctx.error(f"expected {_type_name(tp)}, got {value!r}", line, path)
    if origin is Literal:
        if value not in get_args(tp):
            ctx.error(f"must be one of {_type_name(tp)}, got {value!r}", line, path)
        return value
    if origin in (list, tuple):
        if not isinstance(value, list):
            ctx.error(f"expected a list, got {value!r}", line, path)
        (item_tp, *rest) = get_args(tp) or (Any,)
        lines = getattr(value, "item_lines", [line] * len(value))
        if origin is tuple and rest and rest[0] is not Ellipsis:
            if len(value) != len(get_args(tp)):
                ctx.error(f"expected {len(get_args(tp))} items, got {len(value)}", line, path)
            return tuple(_convert(v, t, ctx, ln, f"{path}[{i}]")
                         for i, (v, t, ln) in enumerate(zip(value, get_args(tp), lines)))
        items = [_convert(v, item_tp, ctx, ln, f"{path}[{i}]")
                 for i, (v, ln) in enumerate(zip(value, lines))]
        return tuple(items) if origin is tuple else items
    if origin is dict:
        if not isinstance(value, dict):
            ctx.error(f"expected a mapping, got {value!r}", line, path)
        _, vt = get_args(tp) or (Any, Any)
        klines = getattr(value, "key_lines", {})
        return {k: _convert(v, vt, ctx, klines.get(k, line), f"{path}.{k}")
                for k, v in value.items()}
    if dataclasses.is_dataclass(tp):
        return _from_mapping(tp, value, ctx, line, path)
    if tp is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            ctx.error(f"expected a number, got {value!r}", line, path)
        value = float(value)
        if not math.isfinite(value):
            ctx.error(f"must be finite, got {value!r}", line, path)
        return value
    if tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            ctx.error(f"expected an integer, got {value!r}", line, path)
        return value
    if tp is bool:
        if not isinstance(value, bool):
            ctx.error(f"expected true or false, got {value!r}", line, path)
        return value
    if tp is str:
        if not isinstance(value, str):
            ctx.error(f"expected a string, got {value!r}", line, path)
        return value
    if tp is Path:
        if not isinstance(value, str):
            ctx.error(f"expected a path string, got {value!r}", line, path)
        return Path(value)
    raise TypeError(f"config type {tp!r} not supported")  # programming error, not user input


def _validate(value, meta, ctx, line, path):
    c = meta.get("check")
    if not c or value is None:
        return
    if c["choices"] is not None and value not in c["choices"]:
        ctx.error(f"must be one of {', '.join(map(str, c['choices']))}, got {value!r}", line, path)
    if isinstance(value, (int, float)):
        if c["min"] is not None and value < c["min"]:
            ctx.error(f"must be >= {c['min']}, got {value}", line, path)
        if c["max"] is not None and value > c["max"]:
            ctx.error(f"must be <= {c['max']}, got {value}", line, path)
        if c["gt"] is not None and not value > c["gt"]:
            ctx.error(f"must be > {c['gt']}, got {value}", line, path)
        if c["lt"] is not None and not value < c["lt"]:
            ctx.error(f"must be < {c['lt']}, got {value}", line, path)


def _from_mapping(cls, data, ctx: _Ctx, line, path):
    if not isinstance(data, dict):
        ctx.error(f"expected a mapping with keys {', '.join(f.name for f in dataclasses.fields(cls))}"
                  f", got {data!r}", line, path)
    hints = get_type_hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls) if f.init}
    klines = getattr(data, "key_lines", {})
    line = getattr(data, "line", line)
    for key in data:
        if key not in fields:
            near = [n for n in fields if n.split("_")[0] == str(key).split("_")[0]]
            hint = f" (did you mean {', '.join(near)}?)" if near else ""
            ctx.error(f"unknown key{hint}", klines.get(key, line), _join(path, key))
    kwargs = {}
    for name, f in fields.items():
        sub = _join(path, name)
        if name not in data:
            if f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING:
                ctx.error("missing required key", line, sub)
            continue
        kline = klines.get(name, line)
        v = _convert(data[name], hints[name], ctx, kline, sub)
        _validate(v, f.metadata, ctx, kline, sub)
        kwargs[name] = v
    obj = cls(**kwargs)
    post = getattr(obj, "validate", None)
    if post is not None:
        try:
            post()
        except InputError as e:
            # the line of the key it names, where the file has it
            raise InputError(e.message, file=ctx.file, line=klines.get(e.field, line),
                             field=_join(path, e.field or "").rstrip(".") or None) from None
    return obj


def _join(path, key):
    return f"{path}.{key}" if path else str(key)


def from_dict(cls, data, *, file: str | None = None, path: str = ""):
    """Build dataclass ``cls`` from parsed YAML ``data`` strictly."""
    return _from_mapping(cls, data, _Ctx(file), getattr(data, "line", None), path)


def load(cls, path: str | Path, *, section: str | None = None):
    """Load a dataclass from a YAML file (optionally one top-level section of it)."""
    data = load_yaml(path)
    if section is not None:
        if not isinstance(data, dict) or section not in data:
            raise InputError("missing required key", file=str(path), field=section)
        data = data[section]
    return from_dict(cls, data, file=str(path), path=section or "")


def to_dict(obj) -> dict:
    """Dataclass -> plain YAML-ready dict (Paths to strings, tuples to lists)."""
    def conv(v):
        if dataclasses.is_dataclass(v):
            return {f.name: conv(getattr(v, f.name)) for f in dataclasses.fields(v)}
        if isinstance(v, (list, tuple)):
            return [conv(x) for x in v]
        if isinstance(v, dict):
            return {k: conv(x) for k, x in v.items()}
        if isinstance(v, Path):
            return str(v)
        return v
    return conv(obj)


__all__ = ["load", "load_yaml", "loads_yaml", "from_dict", "to_dict", "check", "InputError"]
