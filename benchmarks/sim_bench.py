"""Expert-plan executions per second on one core (grounding + A* navigation included), and save+restore cost."""
from __future__ import annotations

import sys
import time
import timeit
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from benchmarks.common import ALFRED, save  # noqa: E402
from roblm.alfred.trajectories import iter_trajectories  # noqa: E402
from roblm.sim.grounding import Executor, StepIds  # noqa: E402
from roblm.dataset.plan import Plan  # noqa: E402
from roblm.alfred.scene import SceneBuilder  # noqa: E402
from roblm.sim.symbolic import SymbolicSimulator  # noqa: E402


def main() -> None:
    trajs = list(iter_trajectories(ALFRED, ("train", "valid_seen", "valid_unseen")))
    builder = SceneBuilder(ALFRED / "layouts", ALFRED / "ai2thor_object_types.csv", trajs)
    t0 = time.perf_counter()
    scenes = [builder.build(t) for t in trajs]
    build_s = time.perf_counter() - t0
    plans = [Plan.of(t) for t in trajs]
    out = {"trajectories": len(trajs), "scene_builds_per_s": round(len(trajs) / build_s, 1)}
    for mode in ("words", "ids"):
        for rnd in ("cold", "warm"):   # cold: every navigator and route computed once; warm: route cache filled
            ok = 0
            t0 = time.perf_counter()
            for t, sc, p in zip(trajs, scenes, plans):
                ex = Executor(SymbolicSimulator(sc)).run(p, StepIds.of(t) if mode == "ids" else None,
                                                         t.task_type, t.pddl_params)
                ok += ex.success
            s = time.perf_counter() - t0
            out[f"{mode}_{rnd}"] = {"plans_per_s": round(len(trajs) / s, 1), "seconds": round(s, 2),
                                    "success_rate": round(ok / len(trajs), 4)}
    sim = SymbolicSimulator(scenes[0])
    n = 20000
    out["save_restore_us"] = round(timeit.timeit(lambda: sim.restore(sim.save()), number=n) / n * 1e6, 2)
    out["objects_in_scene0"] = len(sim.objects)
    save("sim", out)


if __name__ == "__main__":
    main()
