"""The ``augdrake`` command.

Subcommands are discovered: every module in ``augdrake.cli`` that defines
``register(subparsers)`` adds its own parser and sets ``func`` (called with the parsed args,
returning an exit status). Bad input (``InputError``) prints one line and exits with status 2,
as does a path that cannot be read or written (an ``OSError`` naming a file).
"""

from __future__ import annotations

import argparse
import importlib
import pkgutil
import sys

from ..errors import InputError


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="augdrake",
        description="Faster-than-real-time hybrid underwater glider simulator (Drake).")
    parser.add_argument("--version", action="version", version=f"augdrake {version()}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    from .. import cli as pkg
    for info in sorted(pkgutil.iter_modules(pkg.__path__), key=lambda i: i.name):
        if info.name.startswith("_") or info.name == "main":
            continue
        mod = importlib.import_module(f"{pkg.__name__}.{info.name}")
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
    parser = build_parser()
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


if __name__ == "__main__":
    sys.exit(main())
