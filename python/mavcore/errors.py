"""Exceptions raised on bad input, naming the file and line at fault."""

from __future__ import annotations

from pathlib import Path


class DataFormatError(ValueError):
    """Malformed or inconsistent input data.

    The message starts with ``file:line:`` (line omitted when the fault is not
    tied to a line), so that editors and terminals can jump to it.
    """

    def __init__(self, path: str | Path, message: str, line: int | None = None):
        self.path = Path(path)
        self.line = line
        self.reason = message
        where = f"{self.path}:{line}" if line is not None else f"{self.path}"
        super().__init__(f"{where}: {message}")


def one_line_reason(exc: BaseException) -> str:
    """The error as one line: a pydantic ValidationError (a bad option or config value)
    prints as ``Model: field: message`` instead of its multi-line report."""
    from pydantic import ValidationError

    if isinstance(exc, ValidationError):
        first = exc.errors()[0]
        where = ".".join(str(p) for p in first["loc"])
        more = f" (and {exc.error_count() - 1} more)" if exc.error_count() > 1 else ""
        return f"{exc.title}: {where}: {first['msg']}{more}"
    return " ".join(str(exc).split("\n"))
