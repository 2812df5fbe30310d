"""Errors for bad user input.

Every problem with a file a user wrote (vehicle, scenario, mission, data) is raised as an
``InputError`` that knows the file, the line and the field, so the CLI can print one line and
exit with status 2 instead of a traceback from deep inside the simulator.
"""

from __future__ import annotations


class InputError(ValueError):
    """A problem in user input, located as precisely as we can."""

    def __init__(self, message: str, *, file: str | None = None, line: int | None = None,
                 field: str | None = None):
        self.message = message
        self.file = file
        self.line = line
        self.field = field
        super().__init__(self.one_line())

    def one_line(self) -> str:
        where = ""
        if self.file:
            where = str(self.file)
            if self.line is not None:
                where += f":{self.line}"
            where += ": "
        what = f"{self.field}: " if self.field else ""
        return f"{where}{what}{self.message}"


def stop_reason(e: Exception) -> str:
    """One line saying why a simulation could not go on: an InputError with its file, line and
    field (data the run has left), else the first line of a Drake/plant RuntimeError."""
    return e.one_line() if isinstance(e, InputError) else str(e).splitlines()[0]


def read_input_text(path) -> str:
    """A user's text file (BOM tolerated); an unreadable or non-UTF-8 file is an InputError
    naming it, and for a bad byte the line and column it stands on."""
    from pathlib import Path
    try:
        data = Path(path).read_bytes()
    except OSError as e:
        raise InputError(f"cannot read file ({e.strerror})", file=str(path)) from None
    if data.startswith(b"\xef\xbb\xbf"):
        data = data[3:]   # decode's error offsets must count from the text, not the BOM
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as e:
        line = data.count(b"\n", 0, e.start) + 1
        col = e.start - (data.rfind(b"\n", 0, e.start) + 1) + 1
        raise InputError(f"not UTF-8 text: byte 0x{data[e.start]:02x} at column {col} "
                         "(save the file as UTF-8)", file=str(path), line=line) from None