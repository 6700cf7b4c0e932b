"""Planners behind one interface (roblm.planners.base): expert, Fast Downward (fd/), RobLM (lm/).

A new planner is one module with a `Planner` subclass and one line here; the registry names classes by path so
that choosing a planner imports only its module (no torch for `expert` or `fd`)."""
from __future__ import annotations

import importlib

PLANNERS = {
    "roblm": "roblm.planners.lm.planner:RobLMPlanner",
    "fd": "roblm.planners.fd.planner:FDPlanner",
    "expert": "roblm.planners.expert:ExpertPlanner",
}


def planner_class(name: str):
    if name not in PLANNERS:
        raise ValueError(f"unknown planner {name!r}: one of {', '.join(PLANNERS)}")
    module, cls = PLANNERS[name].split(":")
    return getattr(importlib.import_module(module), cls)


def make_planner(cfg, world=None):
    """The planner `cfg.planner` names, built on `world` where it plans from trajectories and scenes."""
    return planner_class(cfg.planner)(cfg, world)
