"""The ``augdrake`` command.

Subcommands are discovered: every module in ``augdrake.cli`` that defines
``register(subparsers)`` adds its own parser and sets ``func`` (called with the parsed args,
returning an exit status). Bad input (``InputError``) prints one line and exits with status 2,
as does a path that cannot be read or written (an ``OSError`` naming a file).
"""

from __future__ import annotations

import argparse
import gc
import importlib
import os
import pkgutil
import sys

from ..errors import InputError


def build_parser(argv: list[str] | None = None) -> argparse.ArgumentParser:
    """The whole parser, or (``argv`` naming a command) only that command's: each subcommand
    is the module of its name, and importing them all costs ~2 s (``linearize`` alone pulls in
    scipy.optimize) that ``simulate`` does not need."""
    parser = argparse.ArgumentParser(
        prog="augdrake",
        description="Faster-than-real-time hybrid underwater glider simulator (Drake).")
    parser.add_argument("--version", action="version", version=f"augdrake {version()}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    from .. import cli as pkg
    names = [i.name for i in sorted(pkgutil.iter_modules(pkg.__path__), key=lambda i: i.name)
             if not i.name.startswith("_") and i.name != "main"]
    command = next((a for a in (argv or []) if not a.startswith("-")), None)
    if command in names and "--version" not in (argv or []):
        names = [command]
    for name in names:
        mod = importlib.import_module(f"{pkg.__name__}.{name}")
        if hasattr(mod, "register"):
            mod.register(sub)
    return parser


def version() -> str:
    """The installed distribution's version (its metadata), else the source tree's."""
    from importlib.metadata import PackageNotFoundError
    from importlib.metadata import version as dist_version
    try:
        return dist_version("augdrake")
    except PackageNotFoundError:    # run from a source tree that was never installed
        from .. import __version__
        return __version__


def main(argv: list[str] | None = None) -> int:
    if argv is None:
        argv = sys.argv[1:]
    parser = build_parser(argv)
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    try:
        return int(args.func(args) or 0)
    except InputError as e:
        print(f"augdrake {args.command}: error: {e.one_line()}", file=sys.stderr)
        return 2
    except OSError as e:
        if not getattr(e, "filename", None):
            raise
        # a folder that cannot be made, a file that cannot be written: the user's path
        print(f"augdrake {args.command}: error: {e.filename}: {e.strerror}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"augdrake {args.command}: interrupted", file=sys.stderr)
        return 130


def console() -> None:
    """The ``augdrake`` command: :func:`main`, then exit without tearing the interpreter down.
    Every output is written and closed when ``main`` returns; what is left is freeing the
    diagram, pydrake's and numba's objects one by one, 0.5-1.5 s of a one-minute ``simulate``
    (measured here) for nothing. ``batch`` is left to exit normally: Dask's exit handlers close
    its cluster.

    The cyclic garbage collector starts a collection every 10,000 net container allocations
    instead of 700: start-up (numpy, pydrake, numba's registries, matplotlib, the diagram)
    makes ~200,000 objects that live to the end, which the older generations' collections
    walk again and again; at the default a one-minute ``simulate`` spent 0.29 s of its 2.6 s
    CPU in 519 collections (measured; 35 collections, 0.09 s now). Cyclic garbage is still
    freed, a little later."""
    gc.set_threshold(10_000, 10, 10)
    argv = sys.argv[1:]
    rc = main(argv)
    if "batch" in argv:
        sys.exit(rc)
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(rc)


if __name__ == "__main__":
    console()
