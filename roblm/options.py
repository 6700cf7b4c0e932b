"""Options as dataclasses: a field with its help text, and a dataclass's fields as command-line options."""
from __future__ import annotations

from dataclasses import field, fields


def opt(default, help_text, **kw):
    """A dataclass field that is a command-line option (`choices=` and more go to argparse)."""
    return field(default=default, metadata={"help": help_text, **kw})


def add_dataclass_args(parser, cls, skip=()) -> None:
    """A dataclass's fields as options (`--field-name`), with their help text, types and choices."""
    for f in fields(cls):
        if f.name in skip:
            continue
        name = "--" + f.name.replace("_", "-")
        h = f.metadata.get("help", "")
        if f.type in ("bool", bool):
            parser.add_argument(name, action="store_true", default=f.default, help=h)
            continue
        typ = {"int": int, "float": float}.get(str(f.type), str)
        parser.add_argument(name, type=typ, default=f.default, choices=f.metadata.get("choices"),
                            help=h if "default" in h else f"{h} (default: {f.default})")
