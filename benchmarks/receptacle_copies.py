"""Scenes holding two copies of one THOR object: fixed objects of one type at one place (coordinates equal up to a
rounding, -00.00 = 00.00) of which at least one comes from a plan's spelling, over every scene of the archive.
Pairs that the layout itself lists (a double cabinet's two doors, a centimetre apart, each with its own pose) are
distinct THOR objects and are counted apart. Usage: ROBLM_DATA=<roblm prepare out> python benchmarks/receptacle_copies.py
[--label before|after] (run it from another checkout with PYTHONPATH to measure that code)."""
from __future__ import annotations

import argparse
import os
import sys
import time
from collections import Counter

from roblm.alfred.trajectories import SkipReport, parse_object_id
from roblm.dataset.samples import evaluation_builder, evaluation_trajectories

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
from benchmarks.common import ALFRED, save  # noqa: E402


def near(a, b) -> bool:
    # roblm.alfred.scene.same_place, written here: the script also measures checkouts from before it existed
    return all(abs(x - y) <= 0.0101 for x, y in zip(a, b))


def copies(scene, layout_ids: set[str]) -> tuple[list[tuple[str, str]], list[tuple[str, str]]]:
    """(pairs with a plan-spelled member, pairs the layout lists itself) of one scene."""
    fixed = sorted((o for o in scene.objects.values() if not o.movable), key=lambda o: o.object_id)
    parsed = {o.object_id: parse_object_id(o.object_id) for o in fixed}
    plan, layout = [], []
    for i, a in enumerate(fixed):
        ta, pa = parsed[a.object_id]
        for c in fixed[i + 1:]:
            tc, pc = parsed[c.object_id]
            if ta == tc and near(pa, pc):
                both = a.object_id in layout_ids and c.object_id in layout_ids
                (layout if both else plan).append((a.object_id, c.object_id))
    return plan, layout


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--label", default="after")
    ap.add_argument("--splits", default="train,valid_seen,valid_unseen")
    args = ap.parse_args()
    data = os.environ["ROBLM_DATA"]
    t0 = time.time()
    splits = tuple(args.splits.split(","))
    trajs = evaluation_trajectories(str(ALFRED), data, splits, SkipReport())
    builder = evaluation_builder(str(ALFRED / "layouts"), "", trajs, data)
    per_split, plans_with, layout_pairs, types, examples = Counter(), Counter(), Counter(), Counter(), []
    fridges, plans_of = Counter(), set()
    for t in trajs:
        scene = builder.build(t)
        layout_ids = set(builder._layout(t.floor_plan).receptacle_poses)
        plan, layout = copies(scene, layout_ids)
        per_split[t.split] += 1
        fridges[(t.split, t.floor_plan)] = max(fridges[(t.split, t.floor_plan)],
                                               sum(o.type == "Fridge" for o in scene.objects.values()))
        if plan:
            plans_with[t.split] += 1
            plans_of.add((t.split, t.floor_plan))
            types.update(parse_object_id(a)[0] for a, _ in plan)
            if len(examples) < 20:
                examples.append({"trial": f"{t.split}/{t.trial_id}", "floor_plan": t.floor_plan, "pairs": plan[:3]})
        if layout:
            layout_pairs[t.split] += 1
    valid = ("valid_seen", "valid_unseen")
    floor_plans = sorted({e["floor_plan"] for e in examples})
    save(f"receptacle_copies_{args.label}", {
        "label": args.label, "scenes": dict(per_split),
        "scenes_with_copies": dict(plans_with),
        "valid_scenes_with_copies": sum(plans_with[s] for s in valid),
        "valid_scenes": sum(per_split[s] for s in valid),
        "valid_floor_plans_with_copies": len({fp for s, fp in plans_of if s in valid}),
        "floor_plans_with_copies": len({fp for _, fp in plans_of}),
        "copied_types": dict(types.most_common()),
        "floor_plans_with_two_fridges": sorted({fp for (s, fp), n in fridges.items() if n > 1}),
        "scenes_with_layout_pairs": dict(layout_pairs),
        "examples": examples, "example_floor_plans": floor_plans, "seconds": round(time.time() - t0, 1)})


if __name__ == "__main__":
    main()
