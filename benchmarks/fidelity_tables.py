"""Markdown tables from benchmarks/results/fidelity/*.json (what benchmarks/fidelity.sh wrote)."""
from __future__ import annotations

import json
import sys
from pathlib import Path

DIR = Path(__file__).resolve().parent / "results" / "fidelity"
MODES = ("visible", "location")
TYPES = [("look_at_obj_in_light", "Look"), ("pick_and_place_simple", "Pick Simple"),
         ("pick_and_place_with_movable_recep", "Movable"), ("pick_clean_then_place_in_recep", "Clean"),
         ("pick_cool_then_place_in_recep", "Cool"), ("pick_heat_then_place_in_recep", "Heat"),
         ("pick_two_obj_and_place", "Pick Two")]
MODELS = [("none", "greedy", "none, greedy"), ("none", "sample", "none, sampled k=10 p=0.9"),
          ("none", "constrained", "none, greedy, constrained"), ("sg", "greedy", "scene graph (symbols), greedy"),
          ("sg", "sample", "scene graph (symbols), sampled"), ("sg", "constrained", "scene graph, greedy, constrained")]
# valid_unseen sub-task success in the paper (RobLM, and its Fast Downward baseline)
PAPER = {"GotoLocation": (0.50, 0.39), "PickupObject": (0.75, 0.47), "PutObject": (0.09, 0.33),
         "SliceObject": (0.98, 0.50), "ToggleObject": (0.86, 0.0)}


def load(name: str) -> dict | None:
    f = DIR / f"{name}.json"
    return json.loads(f.read_text()) if f.is_file() else None


def _rates(s: dict) -> tuple[dict[str, float], int, int]:
    """Success per split, successes and total of a simulate summary (the core's, or the older per-command one)."""
    sp = s["by_split"]
    if "rate" in next(iter(sp.values())):
        return {k: v["rate"] for k, v in sp.items()}, s["success"], s["trajectories"]
    ok = round(sum(v["success"] * v["n"] for v in sp.values()))
    return {k: v["success"] for k, v in sp.items()}, ok, s["rows"]


def expert() -> str:
    out = ["| reach | plans from | train | valid_seen | valid_unseen | all | failures by reason |", "|---" * 7 + "|"]
    for m in MODES:
        for how in ("words", "ids"):
            s = load(f"expert_{how}_{m}")
            if s:
                rates, ok, n = _rates(s)
                cells = [f"{rates[k]:.4f}" if k in rates else "-" for k in ("train", "valid_seen", "valid_unseen")]
                reasons = ", ".join(f"{k} {v}" for k, v in s["failure_reasons"].items()) or "none"
                out.append(f"| {m} | {how} | " + " | ".join(cells) + f" | **{ok / n:.4f}** ({ok}/{n}) | {reasons} |")
    return "\n".join(out)


def _per_s(s: dict):
    if "problems_per_s" in s:
        return s["problems_per_s"]
    secs = s["provenance"]["timings"]["shards_s"]
    return round(s["problems"] / secs, 3) if secs else None


def fd() -> str:
    out = ["| reach | problems | solved | solved plans reaching the goal | validator agrees (checked) | "
           "problems/s | simulator failures |", "|---" * 7 + "|"]
    for m in MODES:
        s = load(f"fd_{m}")
        if s:
            fails = "; ".join(f"{f['task']}: {f['reason']}" for f in s["sim_failures"]) or "none"
            out.append(f"| {m} | {s['problems']} | {s['solved_rate']:.4f} | **{s['solved_reach_goal']:.4f}** | "
                       f"{s['validator_simulator_agreement']} ({s['validator_checked']}) | {_per_s(s)} | "
                       f"{fails} |")
    return "\n".join(out)


def models(split: str) -> str:
    out = [f"{split}: action / argument / full-plan accuracy (task success: `visible`, `location`)", "",
           "| model | " + " | ".join(t for _, t in TYPES) + " | mean |", "|---" * (len(TYPES) + 2) + "|"]
    for m, dec, label in MODELS:
        runs = {r: load(f"{m}_{dec}_{r}") for r in MODES}
        if not runs["visible"]:
            continue
        v, loc = runs["visible"]["by_split"][split], (runs["location"] or {}).get("by_split", {}).get(split)
        cells = []
        for t, _ in TYPES:
            a = v["by_task_type"][t]
            sl = f", {loc['by_task_type'][t]['success']:.2f}" if loc else ""
            cells.append(f"{a['action_acc']:.2f} / {a['argument_acc']:.2f} / {a['full_acc']:.2f} "
                         f"({a['success']:.2f}{sl})")
        mv = v["mean_over_task_types"]
        sl = f", {loc['mean_over_task_types']['success']:.3f}" if loc else ""
        cells.append(f"**{mv['action_acc']:.3f} / {mv['argument_acc']:.3f} / {mv['full_acc']:.3f}** "
                     f"({mv['success']:.3f}{sl})")
        out.append(f"| {label} | " + " | ".join(cells) + " |")
    return "\n".join(out)


def subtasks() -> str:
    out = ["| sub-task (valid_unseen) | paper RobLM | paper FD | " + " | ".join(
        f"{label} ({r})" for m, d, label in MODELS if d == "greedy" for r in MODES) + " |",
        "|---" * (3 + 2 * sum(d == "greedy" for _, d, _ in MODELS)) + "|"]
    runs = [load(f"{m}_{d}_{r}") for m, d, _ in MODELS if d == "greedy" for r in MODES]
    for action, (rob, fdp) in PAPER.items():
        cells = [f"{r['by_split']['valid_unseen']['subtask_success_by_action'].get(action, float('nan')):.2f}"
                 if r else "-" for r in runs]
        out.append(f"| {action} | {rob:.2f} | {fdp:.2f} | " + " | ".join(cells) + " |")
    return "\n".join(out)


def main() -> int:
    parts = {"expert": expert(), "fd": fd(), "seen": models("valid_seen"), "unseen": models("valid_unseen"),
             "subtasks": subtasks()}
    for m in MODES:
        f = DIR / f"check_{m}.md"
        if f.is_file():
            parts[f"check_{m}"] = f.read_text().split("\n{")[0].strip()
    which = sys.argv[1:] or list(parts)
    for k in which:
        print(f"<!-- {k} -->\n{parts[k]}\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
