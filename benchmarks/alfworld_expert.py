"""roblm's planner expert (`extra.expert_plan`, `roblm.env.alfworld_expert`) against ALFWorld's own, on ALFWorld's game
files: at the start of every game, in both logics, is its plan the walkthrough ALFWorld's planner gave (recorded in
tests/data/alfworld_files/)? And from a state off that plan (3 seeded random admissible commands in), does its new
plan win?

  python benchmarks/alfworld_expert.py --data DIR      # DIR holds json_2.1.1/ (tar xJf ../shared/alfworld/...)

Writes benchmarks/results/alfworld_expert.json."""
from __future__ import annotations

import argparse
import random
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from benchmarks.common import save  # noqa: E402
from roblm.env.alfworld_expert import SEARCH, plan_from  # noqa: E402
from roblm.env.alfworld_files import LOGICS, game_data, load, read_transcripts  # noqa: E402

TRANSCRIPTS = Path(__file__).resolve().parents[1] / "tests" / "data" / "alfworld_files"


def one_logic(data: Path, logic: str) -> dict:
    games = read_transcripts(TRANSCRIPTS / f"{logic}.json.xz")["games"]
    equal, won, lengths, seconds, differ = 0, 0, [], [], []
    for rec in games:
        path = data / rec["game"]
        game, gd = load(path, logic), game_data(path, logic)
        t = time.perf_counter()
        plan = plan_from(game, gd) or []
        seconds.append(time.perf_counter() - t)
        equal += plan == rec["walkthrough"]
        if plan != rec["walkthrough"]:
            differ.append({"game": rec["game"], "roblm": plan, "alfworld": rec["walkthrough"]})
        lengths.append((len(plan), len(rec["walkthrough"])))
        rng = random.Random(f"{rec['game']}|{logic}")
        for _ in range(3):
            game.step(rng.choice(game.admissible))
        for cmd in plan_from(game, gd) or []:
            game.step(cmd)
        won += game.won
    return {"games": len(games), "start_plan_equal": equal, "longer": sum(a > b for a, b in lengths),
            "shorter": sum(a < b for a, b in lengths), "replanned_after_3_random_won": won,
            "seconds_per_plan_mean": round(sum(seconds) / len(seconds), 3), "seconds_per_plan_max": round(max(seconds), 2),
            "differ": differ}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", type=Path, required=True, help="the folder holding json_2.1.1/")
    a = ap.parse_args()
    out: dict = {"search": SEARCH}
    for logic in LOGICS:
        out[logic] = one_logic(a.data, logic)
        print(logic, {k: v for k, v in out[logic].items() if k != "differ"}, flush=True)
    save("alfworld_expert", out)


if __name__ == "__main__":
    main()
