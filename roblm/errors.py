"""A user's error (a missing or unreadable path, a folder that is not what a command reads, a corrupt file, a bad
value) becomes one line on stderr naming the command, the thing and what is wrong, and exit 2; any other error
keeps its traceback (exit 1); `--debug` shows the traceback of a user's error too."""
from __future__ import annotations

import json
import sys
import traceback

PATH_ERRORS = (FileNotFoundError, NotADirectoryError, IsADirectoryError, PermissionError)
EXIT_USER, EXIT_BUG = 2, 1


class UserError(ValueError):
    """Something the user can mend (a path, a file, a value), said in one line."""


class CorruptFile(UserError):
    """A file that is there but cannot be read as what it should be."""

    def __init__(self, path, what: str, cause: BaseException | None = None):
        why = f" ({type(cause).__name__}: {str(cause).splitlines()[0][:200]})" if cause else ""
        super().__init__(f"{path}: not a readable {what}{why}")


def user_message(e: BaseException) -> str | None:
    """The one line a user's error is said in, or None where it is not one (a bug: the traceback is shown)."""
    if isinstance(e, UserError):
        return " ".join(str(e).split("\n"))
    if isinstance(e, PATH_ERRORS):
        what = e.strerror or {FileNotFoundError: "not found", NotADirectoryError: "not a folder",
                              IsADirectoryError: "a folder, not a file", PermissionError: "permission denied"}[type(e)]
        if e.filename:
            return f"{e.filename}: {what}"
        # pyarrow's and pandas' errors carry only a message; a bare path is said with what is wrong with it
        return f"{e}: {what}" if len(e.args) == 1 and str(e).startswith(("/", ".")) and " " not in str(e) else str(e)
    if isinstance(e, json.JSONDecodeError):
        return f"not valid JSON: {e}"
    try:
        import pyarrow as pa
        if isinstance(e, (pa.ArrowInvalid, pa.ArrowIOError)):
            return f"not a readable Parquet file: {str(e).splitlines()[0]}"
    except ImportError:
        pass
    return None


def run_command(prog: str, fn, debug: bool = False) -> int:
    """fn()'s exit code; a user's error said in one line (exit 2), anything else raised with its traceback."""
    try:
        return fn()
    except KeyboardInterrupt:
        print(f"{prog}: interrupted", file=sys.stderr)
        return 130
    except SystemExit:
        raise
    except BaseException as e:
        msg = user_message(e)
        if msg is None:
            raise
        if debug:
            traceback.print_exc()
        print(f"{prog}: {msg}", file=sys.stderr)
        return EXIT_USER
