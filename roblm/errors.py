"""A user's error (the UserError family: a missing or unreadable path, a folder that is not what a command reads, a
corrupt file, a bad value) becomes one line on stderr naming the command, the thing and what is wrong, and exit 2;
any other error keeps its traceback (exit 1); `--debug` shows the traceback of a user's error too."""
from __future__ import annotations

import sys
import traceback

EXIT_USER, EXIT_BUG = 2, 1
INTERRUPTED: list = []   # what ends pending work when a command is interrupted (requests in flight: their sockets)


def on_interrupt(fn) -> None:
    """Call fn() when a command is interrupted (SIGINT), before it exits: pending work that a thread waits on ends,
    so the process does not wait for it at exit."""
    INTERRUPTED.append(fn)


class UserError(ValueError):
    """Something the user can mend (a path, a file, a value), said in one line."""


class CorruptFile(UserError):
    """A file that is there but cannot be read as what it should be."""

    def __init__(self, path, what: str, cause: BaseException | None = None):
        why = f" ({type(cause).__name__}: {str(cause).splitlines()[0][:200]})" if cause else ""
        super().__init__(f"{path}: not a readable {what}{why}")


class MissingInput(UserError, FileNotFoundError):
    """A path a user named (or a folder a command reads) that is not there: a user's error, and a
    FileNotFoundError to code that catches one."""


def user_message(e: BaseException) -> str | None:
    """The one line a user's error (the UserError family) is said in, or None for anything else: a bug, whose
    traceback is shown (a command turns what a user can mend into a UserError where it reads the input)."""
    if isinstance(e, UserError):
        return " ".join(str(e).split("\n"))
    return None


def run_command(prog: str, fn, debug: bool = False) -> int:
    """fn()'s exit code; a user's error said in one line (exit 2), anything else raised with its traceback."""
    try:
        return fn()
    except KeyboardInterrupt:
        for fn in INTERRUPTED:
            fn()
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
