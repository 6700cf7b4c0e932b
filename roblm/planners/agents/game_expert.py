"""The expert of ALFWorld's own game files: Fast Downward on the game's own domain and problem, its plan said in the
game's own command templates (as ALFWorld's planner expert, `AlfredExpert(expert_type="planner")`, says it)."""
from __future__ import annotations

from pathlib import Path

from roblm.env.alfworld_expert import plan_commands


def game_file(folder: str, split: str, trial_id: str) -> Path:
    found = sorted((Path(folder) / "json_2.1.1" / split).glob(f"*/{trial_id}/game.tw-pddl"))
    if not found:
        raise FileNotFoundError(f"no game.tw-pddl of {split}/{trial_id} under {folder}/json_2.1.1")
    return found[0]


def planned_commands(cfg, key: tuple) -> list[str]:
    split, trial_id, _ = key
    return plan_commands(game_file(cfg.alfworld_data, split, trial_id), cfg.alfworld_logic)
