"""`roblm check-simulator`'s corrupted expert plans (sample, validation, seed 0) on the THOR backend's stand-in under
`visible`, THOR's default receptacle types (ALFRED's object-type table) applied to unforced puts: plans reaching the
goal with the put as sent now (forced, as ALFRED's env) and as before fe0f065 (unforced), beside the symbolic
simulator."""
import collections
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from benchmarks.common import ALFRED, save  # noqa: E402
from roblm.alfred.trajectories import iter_trajectories  # noqa: E402
from roblm.alfred.scene import SceneBuilder  # noqa: E402
from roblm.dataset.plan import parse_plan  # noqa: E402
from roblm.sim.check_simulator import corrupted  # noqa: E402
from roblm.sim.grounding import Executor  # noqa: E402
from roblm.sim.symbolic import SymbolicSimulator  # noqa: E402
from roblm.sim.thor import ThorBackend, ThorOptions  # noqa: E402
from roblm.sim.thor_standin import StandInController  # noqa: E402

every = list(iter_trajectories(ALFRED / "sample", ("train", "valid_seen", "valid_unseen")))
builder = SceneBuilder(ALFRED / "layouts", ALFRED / "ai2thor_object_types.csv", every)
fits = builder.types.compatible


class Unforced(StandInController):
    """The request as ThorSimulator.put sent it before fe0f065 under `visible`: forceAction False."""
    def step(self, action=None, **args):
        if action == "PutObject":
            args["forceAction"] = False
        return super().step(action=action, **args)


backends = {"symbolic": None,
            "thor_now": ThorBackend(ThorOptions(reach="visible"), controller=StandInController(fits=fits)),
            "thor_before": ThorBackend(ThorOptions(reach="visible"), controller=Unforced(fits=fits))}
n = collections.Counter()
ok = {b: collections.Counter() for b in backends}
for traj, scene, name, text, ids in corrupted([t for t in every if t.split != "train"], builder, 0):
    n[name] += 1
    plan = parse_plan(text).plan
    for b, be in backends.items():
        sim = SymbolicSimulator(scene, "visible") if be is None else be(builder.build(traj), traj)
        ok[b][name] += Executor(sim).run(plan, ids, traj.task_type, traj.pddl_params).success
print(f"{'corruption':24} {'n':>3} " + " ".join(f"{b:>11}" for b in backends))
for name in n:
    print(f"{name:24} {n[name]:3d} " + " ".join(f"{ok[b][name]:11d}" for b in backends))
save("thor_puts", {"plans": dict(n), "reaching_the_goal": {b: dict(c) for b, c in ok.items()}})
