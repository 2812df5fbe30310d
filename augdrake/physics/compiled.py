"""Machine-code float versions of the scalar-generic physics, derived from the same source.

The physics functions (``glider_derivatives``, ``flight_derivatives``, ...) take a math
namespace ``m`` first so one source serves float, AutoDiffXd and Expression. In float
simulation a derivative evaluation costs ~17 us of Python arithmetic, which radau3's
finite-difference Jacobians repeat ~20 times per step. Here the *same* module source is
rewritten mechanically (``m.sin`` -> ``math.sin``, ``m.min`` -> ``min``, the ``m`` argument
dropped, constants dataclasses read as float arrays) and compiled with numba, so there is still
one model: no hand-written second copy to keep equal. tests/core/test_compiled_physics.py checks
the compiled functions against the Python float path over random states (they agree to
rounding; numba does not reorder or fuse floating-point operations by default).

The rewritten source is written to a cache folder (``$AUGDRAKE_CACHE`` or
``~/.cache/augdrake/numba``) named by a hash of its text, so numba's on-disk cache skips the
~2-5 s compilation in later processes (batch workers, CLI runs); a small index named by a hash
of the original sources points a later process at that file without the rewrite.

Set ``AUGDRAKE_COMPILED=0`` to run the pure Python float path (e.g. to profile it).
"""

from __future__ import annotations

import ast
import hashlib
import importlib.util
import inspect
import os
import sys

import numpy as np
from dataclasses import fields, is_dataclass
from pathlib import Path

# Attributes of a math namespace and what they become in the compiled source.
_M_ATTRS = {"sin": "math.sin", "cos": "math.cos", "tan": "math.tan", "atan2": "math.atan2",
            "asin": "math.asin", "sqrt": "math.sqrt", "exp": "math.exp", "log": "math.log",
            "min": "min", "max": "max", "abs": "abs", "is_float": "True"}

_modules: dict = {}


def enabled() -> bool:
    if os.environ.get("AUGDRAKE_COMPILED", "1") in ("0", "false", "no"):
        return False
    return importlib.util.find_spec("numba") is not None


def _cache_dir() -> Path:
    root = os.environ.get("AUGDRAKE_CACHE")
    return Path(root) / "numba" if root else Path.home() / ".cache" / "augdrake" / "numba"


class _Rewrite(ast.NodeTransformer):
    """Drop the ``m`` parameter (and the ``m`` argument of calls to rewritten functions),
    replace ``m.<attr>``, and remove calls to ``stripped`` functions (checks that raise with a
    formatted message; the caller runs them in Python)."""

    def __init__(self, takes_m: set, stripped: set, records: dict):
        self.takes_m, self.stripped, self.records = takes_m, stripped, records
        self.scope = {}

    def visit_FunctionDef(self, node):
        node.decorator_list = []
        node.returns = None
        # Parameters annotated with a constants dataclass are passed as float arrays.
        self.scope = {}
        for a in node.args.args:
            ann = a.annotation
            if isinstance(ann, ast.Name) and ann.id in self.records:
                self.scope[a.arg] = self.records[ann.id]
            a.annotation = None
        if node.args.args and node.args.args[0].arg == "m":
            node.args.args = node.args.args[1:]
        self.generic_visit(node)
        return node

    def visit_Attribute(self, node):
        if isinstance(node.value, ast.Name):
            if node.value.id == "m" and node.attr in _M_ATTRS:
                return ast.parse(_M_ATTRS[node.attr], mode="eval").body
            index = self.scope.get(node.value.id)
            if index is not None:
                return ast.copy_location(ast.Subscript(
                    value=ast.Name(node.value.id, ast.Load()),
                    slice=ast.Constant(index[node.attr]), ctx=ast.Load()), node)
        return self.generic_visit(node)

    def visit_Expr(self, node):
        call = node.value
        if (isinstance(call, ast.Call) and isinstance(call.func, ast.Name)
                and call.func.id in self.stripped):
            return ast.Pass()
        return self.generic_visit(node)

    def visit_Call(self, node):
        self.generic_visit(node)
        if (isinstance(node.func, ast.Name) and node.func.id in self.takes_m and node.args
                and isinstance(node.args[0], ast.Name) and node.args[0].id == "m"):
            node.args = node.args[1:]
        return node


def _numbers(ns: dict) -> dict:
    """Module-level numeric constants (the physics reads a few, e.g. regularization terms)."""
    return {k: v for k, v in ns.items() if not k.startswith("__")
            and isinstance(v, (int, float)) and not isinstance(v, bool)}


def _reachable(funcs: dict, entries) -> list:
    """Names of the module functions the entries call, directly or not."""
    seen, todo = [], list(entries)
    while todo:
        name = todo.pop()
        if name in seen:
            continue
        seen.append(name)
        for n in ast.walk(funcs[name]):
            if isinstance(n, ast.Name) and n.id in funcs and n.id not in seen:
                todo.append(n.id)
    return seen


def _rewrite(module, entries, stripped) -> tuple[str, list]:
    """The compiled module's source text, and the names of the functions in it."""
    tree = ast.parse(inspect.getsource(module))
    funcs = {n.name: n for n in tree.body if isinstance(n, ast.FunctionDef)}
    consts = {}
    # Functions imported from sibling physics modules (e.g. the flight model uses the 6-DOF
    # kinematics) are rewritten along with the module's own, and so, transitively, are the
    # functions of theirs they call (the plant with actuators calls both models).
    todo = [vars(module)]
    while todo:
        namespace = todo.pop()
        for name, obj in list(namespace.items()):
            if (inspect.isfunction(obj) and name not in funcs
                    and obj.__module__.startswith(__package__)):
                funcs[name] = ast.parse(inspect.getsource(obj)).body[0]
                consts.update(_numbers(obj.__globals__))
                todo.append(obj.__globals__)
    consts.update(_numbers(vars(module)))
    names = _reachable(funcs, entries)
    takes_m = {n for n, f in funcs.items() if f.args.args and f.args.args[0].arg == "m"}
    rw = _Rewrite(takes_m, set(stripped), _records(module))
    body = [rw.visit(funcs[n]) for n in names if n not in stripped]
    src = "import math\n" + "\n\n".join(ast.unparse(ast.fix_missing_locations(f)) for f in body)
    header = "".join(f"{k} = {v!r}\n" for k, v in sorted(consts.items()))
    return header + src + "\n", [n for n in names if n not in stripped]


def _records(module) -> dict:
    return {n: {f.name: i for i, f in enumerate(fields(v))} for n, v in vars(module).items()
            if isinstance(v, type) and is_dataclass(v)}


def _source_key(module, entries, stripped, numba_version: str) -> str:
    """A hash of all that ``_rewrite`` makes its text from: the source files of the module and
    of every physics function its namespace reaches (a superset of the ones it rewrites),
    their numeric constants, the constants dataclasses' fields, the entries, this rewriter,
    and the Python (``ast.unparse``) and numba versions. Reading and hashing them costs
    under 1 ms; the parse and rewrite it stands for, 52 ms for the plant and 12 ms for the
    ray cast (measured)."""
    h = hashlib.sha1()
    for part in (sys.version, numba_version, repr(list(entries)), repr(list(stripped)),
                 repr(sorted(_records(module).items()))):
        h.update(part.encode() + b"\0")
    h.update(Path(__file__).read_bytes())
    seen, todo, spaces = set(), [vars(module)], []
    while todo:
        namespace = todo.pop()
        if id(namespace) in seen:
            continue
        seen.add(id(namespace))
        spaces.append(namespace)
        for obj in list(namespace.values()):
            if inspect.isfunction(obj) and obj.__module__.startswith(__package__):
                todo.append(obj.__globals__)
    for namespace in sorted(spaces, key=lambda ns: ns.get("__file__") or ""):
        h.update(repr((namespace.get("__file__"), sorted(_numbers(namespace).items())))
                 .encode())
        h.update(Path(namespace["__file__"]).read_bytes())
    return h.hexdigest()[:16]


def compile_module(module, entries, stripped=()):
    """Compiled float versions of ``module``'s functions ``entries`` (a dict name -> numba
    dispatcher). The functions keep their signature minus ``m``; constants dataclasses of the module
    are passed as float arrays (``as_record``)."""
    key = (module.__name__, tuple(entries), tuple(stripped))
    if key in _modules:
        return _modules[key]
    import json

    import numba

    tag = module.__name__.rsplit(".", 1)[-1]
    folder = _cache_dir()
    # The rewritten file of these same sources, found through a small index named by the
    # sources' hash: a later process skips the parse and rewrite, and numba's cache of the
    # file (keyed by its path and stamp) is the one it would use anyway.
    index = path = None
    try:
        src_key = _source_key(module, entries, stripped, numba.__version__)
        index = folder / f"{tag}_src_{src_key}.json"
        known = json.loads(index.read_text())
        path, names = folder / known["file"], list(known["names"])
        if not path.exists():
            path = None
    except (OSError, ValueError, KeyError, TypeError):
        path = None         # not indexed yet (or unreadable): rewrite, and index it
    text = None
    if path is None:
        text, names = _rewrite(module, entries, stripped)
        digest = hashlib.sha1((text + numba.__version__).encode()).hexdigest()[:16]
        path = folder / f"{tag}_{digest}.py"
    try:
        if text is not None:
            folder.mkdir(parents=True, exist_ok=True)
            if not path.exists():
                tmp = path.with_suffix(f".tmp{os.getpid()}")
                tmp.write_text(text)
                tmp.replace(path)   # atomic: parallel batch workers may race here
            if index is not None:
                tmp = index.with_suffix(f".tmp{os.getpid()}")
                tmp.write_text(json.dumps({"file": path.name, "names": names}))
                tmp.replace(index)
        spec = importlib.util.spec_from_file_location(f"_augdrake_nb_{path.stem}", path)
        gen = importlib.util.module_from_spec(spec)
        sys.modules[spec.name] = gen   # numba's cache re-imports it by name
        spec.loader.exec_module(gen)
        cache = True
    except OSError:   # read-only home: compile in memory, without numba's disk cache
        if text is None:
            text, names = _rewrite(module, entries, stripped)
        gen = type(sys)(f"_augdrake_nb_{tag}")
        exec(compile(text, f"<augdrake compiled {tag}>", "exec"), vars(gen))
        cache = False
    ns = vars(gen)
    for n in names:
        ns[n] = numba.njit(cache=cache)(ns[n])
    out = {n: ns[n] for n in entries}
    _modules[key] = out
    return out


def direct(dispatcher, *args):
    """Run ``dispatcher`` once on ``args`` (compiling or loading its machine code for their
    types) and return that machine code's own entry point: later calls skip numba's type
    dispatch of every argument (the plant's derivatives, 7.5 calls a tick: 0.4 of their 6.7 us
    each, measured). Call it only with arguments of those same types (float64 C arrays here:
    the entry point does not dispatch to, or compile, another version)."""
    import numba
    dispatcher(*args)
    return dispatcher.overloads[tuple(numba.typeof(a) for a in args)].entry_point


def as_record(constants) -> np.ndarray:
    """A constants dataclass as the float array the compiled functions read (fields in
    declaration order; booleans as 1.0 / 0.0, which branch the same way)."""
    return np.array([float(getattr(constants, f.name)) for f in fields(constants)])
