"""roblm's reconstructed scenes held to ALFWorld's `initial_state.pddl` of the same trials (AI2-THOR's metadata at
the trial's start): receptacle instances per type, where each pickupable object lies, lamps and openability.

  python benchmarks/alfworld_scenes.py --alfworld-data DIR [--alfred ARCHIVE]

DIR holds `json_2.1.1/<split>/<task>/<trial>/` with `initial_state.pddl` and `traj_data.json` (the shared sample:
`tar xJf ../shared/alfworld/json_2.1.1_valid_train.tar.xz -C DIR`). ARCHIVE (the shared ALFRED archive by
default) gives the plans' evidence (receptacles they visit, pickups), read from its train split, the trials' split,
as `roblm prepare` reads it. Two builds of every trial are measured:
- `alfred`: from ALFRED's data alone (layouts, plans), as for a trial nobody has ALFWorld's files of;
- `alfred+alfworld`: with the ALFWorld files of the floor plan's *other* trials (`roblm prepare --alfworld-data`);
  a trial's own file never enters its own scene (roblm plays that trial from ALFWorld's game file instead).
Ids are compared as roblm spells THOR's objects (a plan's id a rounding away from THOR's is that object); an object
THOR puts in two receptacles (a pot across two burners) agrees with either."""
from __future__ import annotations

import argparse
import sys
from collections import Counter, defaultdict
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from benchmarks.common import ALFRED, save  # noqa: E402
from roblm.alfred.initial_state import InitialState, iter_initial_states  # noqa: E402
from roblm.alfred.scene import SceneBuilder  # noqa: E402
from roblm.alfred.trajectories import Trajectory, iter_trajectories, load_trajectory  # noqa: E402


def rate(c: Counter) -> float | None:
    return round(c["agree"] / c["n"], 4) if c["n"] else None


def measure(builder: SceneBuilder, states: list[InitialState], trajs: dict[str, Trajectory]) -> dict:
    """Each state's trial built by `builder`, against the state: per type and in all."""
    recs, cont, opened = defaultdict(Counter), defaultdict(Counter), defaultdict(Counter)
    lamps, missing, extra, confusions = Counter(), Counter(), Counter(), Counter()
    for st in states:
        traj = trajs[st.trial_id]
        scene = builder.build(traj)
        canon = {r: builder.canonical(traj.floor_plan, r) for r in st.receptacles}
        fixed = {o for o, ob in scene.objects.items() if ob.receptacle and not ob.movable}
        for r, c in canon.items():
            t = st.types.get(r, "?")
            recs[t]["n"] += 1
            recs[t]["agree"] += c in fixed
            missing[t] += c not in fixed
            if c in fixed:
                opened[t]["n"] += 1
                opened[t]["agree"] += scene.objects[c].openable == (r in st.openable)
        for o in fixed - set(canon.values()):
            extra[scene.objects[o].type] += 1
        for o in sorted(st.pickupable):
            truth = {canon[r] for r in st.contained.get(o, ()) if r in canon}
            if not truth:
                continue   # in a movable receptacle, or in none (held, on the floor)
            t = st.types[min(r for r in st.contained[o] if r in canon)]
            got = scene.containment.get(o) if o in scene.objects else None
            cont[t]["n"] += 1
            cont[t]["agree"] += got in truth
            if got not in truth:
                confusions[f"{t}->{scene.objects[got].type if got in scene.objects else 'absent'}"] += 1
        for lamp in (o for o, t in st.types.items() if t in ("DeskLamp", "FloorLamp")):
            lamps["n"] += 1
            lamps["agree"] += builder.canonical(traj.floor_plan, lamp) in scene.objects
    total = lambda d: sum(d.values(), Counter())   # noqa: E731
    return {
        "trials": len(states),
        "receptacle_instances": {"agree": total(recs)["agree"], "of": total(recs)["n"], "rate": rate(total(recs)),
                                 "missing": {t: n for t, n in missing.most_common() if n}, "extra": dict(extra.most_common())},
        "containment": {"agree": total(cont)["agree"], "of": total(cont)["n"], "rate": rate(total(cont)),
                        "confusions": dict(confusions.most_common(15))},
        "lamps": {"agree": lamps["agree"], "of": lamps["n"], "rate": rate(lamps)},
        "openable_per_instance": {"agree": total(opened)["agree"], "of": total(opened)["n"], "rate": rate(total(opened))},
        "receptacles_by_type": {t: {"agree": c["agree"], "of": c["n"]} for t, c in sorted(recs.items())},
        "containment_by_type": {t: {"agree": c["agree"], "of": c["n"]} for t, c in sorted(cont.items())},
        "openable_by_type": {t: {"agree": c["agree"], "of": c["n"]} for t, c in sorted(opened.items())},
    }


def builders(data: Path, alfred: Path) -> tuple[list[InitialState], dict[str, Trajectory], dict]:
    """The states under `data`, their trajectories, and both builders (ALFRED alone; with the ALFWorld files)."""
    errors: list = []
    states = list(iter_initial_states(data, errors))
    if errors:
        print(f"{len(errors)} unreadable files, left out: {[str(e) for e in errors[:3]]}", file=sys.stderr)
    folders = {p.parent.name: p.parent for p in (data / "json_2.1.1").glob("*/*/*/traj_data.json")}
    trajs = {s.trial_id: load_trajectory(folders[s.trial_id] / "traj_data.json", "train") for s in states}
    plans = {s.floor_plan for s in states}
    evidence = [t for t in iter_trajectories(alfred, ("train",)) if t.floor_plan in plans]
    out = {}
    for name, with_states in (("alfred", False), ("alfred+alfworld", True)):
        b = SceneBuilder(alfred / "layouts", alfred / "ai2thor_object_types.csv", evidence)
        for s in states if with_states else ():
            b.add_state(s)
        out[name] = b
    return states, trajs, out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--alfworld-data", type=Path, required=True, help="the folder holding json_2.1.1/")
    ap.add_argument("--alfred", type=Path, default=ALFRED, help="ALFRED's data: json_2.1.0 (or its archive), layouts/")
    ap.add_argument("--name", default="alfworld_scenes", help="benchmarks/results/<name>.json")
    a = ap.parse_args()
    states, trajs, built = builders(a.alfworld_data, a.alfred)
    res = {"alfworld_data": str(a.alfworld_data), "alfred_evidence": f"{a.alfred}: train split's plans",
           **{name: measure(b, states, trajs) for name, b in built.items()}}
    for name in built:
        r = res[name]
        print(f"[{name}] receptacle instances {r['receptacle_instances']['agree']}/{r['receptacle_instances']['of']}"
              f" = {r['receptacle_instances']['rate']}, containment {r['containment']['agree']}/"
              f"{r['containment']['of']} = {r['containment']['rate']}, lamps {r['lamps']['agree']}/{r['lamps']['of']}"
              f", openable per instance {r['openable_per_instance']['rate']}")
    save(a.name, res)



if __name__ == "__main__":
    main()
