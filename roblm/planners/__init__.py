"""Planners behind one interface (roblm.planners.base): expert, Fast Downward (fd/), RobLM (lm/), plans from a
file (file.py), prompted LLMs (llm/), and any planner from outside: `module:Class`, or a name that an installed
package registers in the entry-point group `roblm.planners`.

A new built-in planner is one module with a `Planner` subclass and one line here; the registry names classes by
path so that choosing a planner imports only its module (no torch for `expert`, `fd`, `file` or `llm`)."""
from __future__ import annotations

import importlib
import re

PLANNERS = {
    "roblm": "roblm.planners.lm.planner:RobLMPlanner",
    "fd": "roblm.planners.fd.planner:FDPlanner",
    "expert": "roblm.planners.expert:ExpertPlanner",
    "file": "roblm.planners.file:FilePlanner",
    "llm": "roblm.planners.llm.planner:LLMPlanner",
}
ENTRY_POINTS = "roblm.planners"     # [project.entry-points."roblm.planners"] name = "pkg.module:Class"
_SPEC = re.compile(r"^[A-Za-z_][\w.]*:[A-Za-z_]\w*$")


class PlannerNotFound(ValueError):
    """A planner name or `module:Class` that names no planner class (an option error: checked before work)."""


def entry_points(group: str = ENTRY_POINTS) -> dict[str, str]:
    """Classes that installed packages register in an entry-point group: name -> `module:Class` (never imported
    here)."""
    from importlib.metadata import entry_points as eps
    return {e.name: e.value for e in eps(group=group)}


def installed_planners() -> dict[str, str]:
    """Every planner a run can name: the built-in ones, then those of installed packages."""
    return PLANNERS | {k: v for k, v in entry_points().items() if k not in PLANNERS}


def is_external(name: str) -> bool:
    """A planner roblm does not ship: `module:Class` or an installed package's entry point."""
    return name not in PLANNERS


def named_class(name: str, builtin: dict[str, str], group: str, base: type, what: str, error: type):
    """The class a built-in name, an entry point of `group` or `module:Class` names, a subclass of `base`;
    `error(message)` says why not (what: "planner", "agent")."""
    installed = builtin | {k: v for k, v in entry_points(group).items() if k not in builtin}
    path = installed.get(name)
    if path is None and ":" in name:
        if not _SPEC.match(name):
            raise error(f"--planner {name!r}: a{'n' if what[0] in 'aeiou' else ''} {what} class is named as "
                        f"package.module:Class")
        path = name
    if path is None:
        raise error(f"unknown {what} {name!r}: one of {', '.join(installed)}, or package.module:Class")
    module, cls = path.split(":")
    try:
        obj = getattr(importlib.import_module(module), cls)
    except ImportError as e:
        raise error(f"--planner {name}: cannot import {module} ({e}); is its package installed, or on "
                    f"PYTHONPATH on every node?") from e
    except AttributeError as e:
        raise error(f"--planner {name}: {module} has no {cls}") from e
    if not (isinstance(obj, type) and issubclass(obj, base)):
        raise error(f"--planner {name}: {path} is not a {base.__module__}.{base.__name__} subclass")
    return obj


def planner_class(name: str):
    """The class a planner name, an entry point or `module:Class` names; PlannerNotFound says why not."""
    from roblm.planners.base import Planner
    return named_class(name, PLANNERS, ENTRY_POINTS, Planner, "planner", PlannerNotFound)


def make_planner(cfg, world=None):
    """The planner `cfg.planner` names, built on `world` where it plans from trajectories and scenes."""
    return planner_class(cfg.planner)(cfg, world)
