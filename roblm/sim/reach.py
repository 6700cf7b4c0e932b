"""What the simulated agent can act on: `visible` (AI2-THOR's camera, roblm.alfred.camera) or `location`
(ALFRED's PDDL: the receptacle instance gone to, what lies in or on it, what is held)."""
from __future__ import annotations

REACH_MODES = ("visible", "location")


def check_mode(reach: str) -> str:
    if reach not in REACH_MODES:
        raise ValueError(f"reach must be one of {', '.join(REACH_MODES)}, not {reach!r}")
    return reach
