"""Whether ALFRED's expert takes the nearest instance: for each trajectory whose first picked-up type lies in
several receptacle types at the start, is the receptacle its plan walks to the nearest one to the agent's start
(straight line to the receptacle's interaction pose, and A* path length)? And is the picked instance the one
nearest the start among the instances of its type? A rule the expert followed would let a goal-only model (or a
selector) match its GotoLocation arguments.

Usage: ROBLM_DATA=<prepare out> [SPLITS=valid_seen,valid_unseen] python benchmarks/expert_choice.py
→ benchmarks/results/expert_choice.json"""
from __future__ import annotations

import math
import os
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from benchmarks.common import ALFRED, ROOT, save  # noqa: E402
from roblm.alfred.trajectories import parse_object_id  # noqa: E402
from roblm.dataset.plan import Plan  # noqa: E402
from roblm.dataset.samples import World  # noqa: E402
from roblm.sim.navigation import navigator  # noqa: E402

DATA = os.environ.get("ROBLM_DATA", str(ROOT / "results" / "demo" / "data"))


def split_counts(split: str) -> dict:
    w = World(str(ALFRED), str(ALFRED / "layouts"), DATA, (split,))
    c = {"trajectories": 0, "first_pickup_in_several_receptacle_types": 0, "nearest_straight": 0, "nearest_path": 0,
         "walks_elsewhere": 0, "several_instances": 0, "picked_nearest_instance": 0}
    for (s, tid), t in w.trajectories.items():
        c["trajectories"] += 1
        sc = w.scene(s, tid)
        steps = Plan.of(t).steps
        if len(steps) < 2 or steps[0].action != "GotoLocation" or steps[1].action != "PickupObject":
            continue
        nav = navigator(sc.floor_plan, sc.grid)
        start = (sc.agent.x, sc.agent.z)
        straight, path = {}, {}
        for inst in sc.instances(steps[1].args[0]):
            rid = sc.containment.get(inst.object_id)
            pose = sc.objects[rid].pose if rid else None
            if pose is None:
                continue
            word = sc.objects[rid].word
            straight[word] = min(straight.get(word, math.inf), math.dist(start, (pose.x, pose.z)))
            path[word] = min(path.get(word, math.inf), nav.route(sc.agent, pose).length_m)
        if len(straight) > 1:
            c["first_pickup_in_several_receptacle_types"] += 1
            goal = steps[0].args[0]
            if goal not in straight:
                c["walks_elsewhere"] += 1
                continue
            c["nearest_straight"] += min(straight, key=straight.get) == goal
            c["nearest_path"] += min(path, key=path.get) == goal
        picked = next((st for st in t.steps if st.action == "PickupObject" and st.object_id), None)
        if picked is not None:
            type_, pos = parse_object_id(picked.object_id)
            inst = [o for o in sc.objects.values() if o.type == type_ and o.movable]
            if len(inst) > 1:
                c["several_instances"] += 1
                took = min(inst, key=lambda o: math.dist(o.position, pos))
                c["picked_nearest_instance"] += took is min(inst, key=lambda o: math.dist(
                    (o.position[0], o.position[2]), start))
    return c


def main() -> None:
    res = {s: split_counts(s) for s in os.environ.get("SPLITS", "valid_seen,valid_unseen").split(",")}
    for c in res.values():
        judged = c["first_pickup_in_several_receptacle_types"] - c["walks_elsewhere"]
        c["share_nearest_straight"] = round(c["nearest_straight"] / judged, 3) if judged else None
        c["share_nearest_path"] = round(c["nearest_path"] / judged, 3) if judged else None
        c["share_picked_nearest_instance"] = round(c["picked_nearest_instance"] / c["several_instances"], 3) \
            if c["several_instances"] else None
    save("expert_choice", {"data": DATA, "splits": res})


if __name__ == "__main__":
    main()
