"""Options as dataclasses, the one mechanism of every command: a field is an option with its help text, type,
choices and default; `add_options` makes a dataclass's fields command-line options, `from_dict` builds the
dataclass from a mapping (a sweep file, a parsed command line) by the same fields and types."""
from __future__ import annotations

import argparse
import dataclasses
import types
import typing
from dataclasses import field, fields

from roblm.errors import UserError


class OptionError(UserError):
    """A bad option: commands exit 2 naming it, before any work (or Ray) starts."""


def opt(default, help_text, **kw):
    """A dataclass field that is an option: `choices=`, `aliases=` (more flags), `metavar=` go to argparse."""
    return field(default=default, metadata={"help": help_text, **kw})


def required(help_text, **kw):
    """A dataclass field that is a required option (no default)."""
    return field(metadata={"help": help_text, **kw})


def _hints(cls) -> dict:
    return typing.get_type_hints(cls)


def _base(tp):
    """The type an option's value has: `int | None` is int, `tuple[str, ...]` is tuple."""
    args = [a for a in typing.get_args(tp) if a is not type(None)]
    if typing.get_origin(tp) in (typing.Union, types.UnionType) and len(args) == 1:
        return _base(args[0])
    return typing.get_origin(tp) or tp


def flag(name: str) -> str:
    return "--" + name.replace("_", "-")


def option_fields(cls, only=None, skip=()) -> list:
    """The fields of `cls` that are options (they have help text), in order; `only` picks and orders them."""
    mine = {f.name: f for f in fields(cls) if "help" in f.metadata and f.name not in skip}
    return [mine[n] for n in only] if only is not None else list(mine.values())


def add_options(parser, cls, only=None, skip=(), defaults: dict | None = None, prefix: str = "") -> None:
    """`cls`'s option fields as `--[prefix-]field-name` options with their help, type, choices and default (a preset
    may set other defaults: `defaults`)."""
    hints, defaults = _hints(cls), defaults or {}
    for f in option_fields(cls, only, skip):
        tp, default = _base(hints[f.name]), defaults.get(f.name, _default(f))
        names = [flag(prefix + f.name), *f.metadata.get("aliases", ())]
        h = f.metadata["help"]
        shown = ",".join(map(str, default)) if isinstance(default, (tuple, list)) else default
        kw = dict(dest=prefix + f.name, default=default, help=h if shown in (None, "", False) or "default" in h
                  else f"{h} (default: {shown})")
        if f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING and f.name not in defaults:
            kw |= {"required": True, "default": None}
        if tp is bool:
            parser.add_argument(*names, action=argparse.BooleanOptionalAction, **kw)
            continue
        if tp in (tuple, list):   # comma-separated on the command line
            kw["type"] = lambda s: tuple(x for x in s.split(",") if x)
        elif tp in (int, float):
            kw["type"] = tp
        parser.add_argument(*names, choices=f.metadata.get("choices"), metavar=f.metadata.get("metavar"), **kw)


def _default(f):
    if f.default is not dataclasses.MISSING:
        return f.default
    return f.default_factory() if f.default_factory is not dataclasses.MISSING else None


def coerce(cls, name: str, value, source: str):
    """A value from a file (YAML) as field `name`'s type: a list for a tuple, a number for a number, true/false
    for a flag; anything else a UserError naming the file, the option and the value."""
    tp = _base(_hints(cls)[name])
    if value is None:
        return None
    if tp in (tuple, list):
        return tuple(value) if isinstance(value, (list, tuple)) else tuple(x for x in str(value).split(",") if x)
    if tp is bool:
        if not isinstance(value, bool):
            raise OptionError(f"{source}: {name}: true or false, not {value!r}")
        return value
    if tp in (int, float):
        if isinstance(value, bool) or tp is int and isinstance(value, float) and not value.is_integer():
            raise OptionError(f"{source}: {name}: {'an integer' if tp is int else 'a number'}, not {value!r}")
        try:
            return tp(value)
        except (TypeError, ValueError):
            raise OptionError(f"{source}: {name}: {'an integer' if tp is int else 'a number'}, not {value!r}") from None
    if tp is str:
        return ",".join(map(str, value)) if isinstance(value, list) else str(value)
    return value


def from_dict(cls, values: dict, source: str, only=None):
    """`cls` built from a mapping of its option fields (dashes or underscores), each value coerced to its type; an
    unknown key is a UserError naming it. Validation is the dataclass's own (`__post_init__`)."""
    names = {f.name for f in option_fields(cls, only)}
    given = {k.replace("-", "_"): v for k, v in values.items()}
    unknown = sorted(set(given) - names)
    if unknown:
        raise OptionError(f"{source}: unknown option(s) {', '.join(unknown)}")
    return cls(**{k: coerce(cls, k, v, source) for k, v in given.items()})


def pick(cls, namespace, only=None, prefix: str = "") -> dict:
    """The values of `cls`'s option fields in a parsed command line (or a mapping of them)."""
    ns = vars(namespace) if not isinstance(namespace, dict) else namespace
    return {f.name: ns[prefix + f.name] for f in option_fields(cls, only) if prefix + f.name in ns}


def add_manners(p, top: bool = True) -> None:
    """-q, -v and --debug; `top=False`: a subcommand's copy, which never resets what the main parser was given (so
    they go before or after the subcommand)."""
    d = (lambda v: v) if top else (lambda v: argparse.SUPPRESS)
    p.add_argument("-q", "--quiet", action="store_const", const=-1, dest="verbosity", default=d(0),
                   help="warnings only")
    p.add_argument("-v", "--verbose", action="store_const", const=1, dest="verbosity", default=d(0),
                   help="debug messages")
    p.add_argument("--debug", action="store_true", default=d(False),
                   help="show the traceback of a user's error too (a bug always shows its own)")


def add_progress_flag(p) -> None:
    p.add_argument("--no-progress", action="store_true", help="no progress bar (or log lines)")


def add_summary_flag(p) -> None:
    p.add_argument("--summary-json", default=None, help="write the run's summary here as JSON")
