"""roblm's goal conditions against ALFRED's own judge (env/tasks.py, loaded unchanged from ../shared) on the final
states of every validation trajectory's expert plan (words and ids) and every check-simulator corruption, both
reach modes: the cases the test suite never builds. Usage: ROBLM_DATA=<roblm prepare out> python
benchmarks/judge_differential.py. Writes results/judge_differential.json (every disagreement listed)."""
from __future__ import annotations

import os
import sys
import tempfile
import time
from collections import Counter
from pathlib import Path

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
from benchmarks.common import ALFRED, save  # noqa: E402
from roblm.alfred.trajectories import SkipReport  # noqa: E402
from roblm.dataset.plan import Plan, parse_plan  # noqa: E402
from roblm.dataset.samples import evaluation_builder, evaluation_trajectories  # noqa: E402
from roblm.sim.check_simulator import corrupted  # noqa: E402
from roblm.sim.goals import env_marks, goal_conditions, thor_metadata  # noqa: E402
from roblm.sim.grounding import Executor, StepIds  # noqa: E402
from roblm.sim.symbolic import SymbolicSimulator  # noqa: E402
from benchmarks.alfred_reference import AlfredJudge, load_tasks, write_reward_config  # noqa: E402


def traj_data(t) -> dict:
    """What ALFRED's task object reads of traj_data.json (the type, the targets, the plan's last action, the scene)."""
    high = [{"planner_action": {"action": s.action}} for s in t.steps] + [{"planner_action": {"action": "End"}}]
    return {"task_type": t.task_type, "pddl_params": t.pddl_params, "plan": {"high_pddl": high},
            "scene": {"floor_plan": t.floor_plan, "scene_num": int(t.floor_plan.removeprefix("FloorPlan"))}}


def main() -> None:
    data = os.environ["ROBLM_DATA"]
    t0 = time.time()
    tasks = load_tasks(ALFRED / "reference")
    rc = write_reward_config(Path(tempfile.mkdtemp()) / "rewards.json")
    trajs = evaluation_trajectories(str(ALFRED), data, ("valid_seen", "valid_unseen"), SkipReport())
    builder = evaluation_builder(str(ALFRED / "layouts"), "", trajs, data)
    cases, agree, success, rules = Counter(), Counter(), Counter(), Counter()
    disagree = []
    for t in trajs:
        judge = AlfredJudge(tasks, traj_data(t), rc)
        runs = [("expert_ids", Plan.of(t).text(), StepIds.of(t))]
        runs += [(name, text, ids) for _, _, name, text, ids in corrupted([t], builder)]
        scene = builder.build(t)
        for reach in ("visible", "location"):
            for name, text, ids in runs:
                sim = SymbolicSimulator(scene, reach)
                Executor(sim).run(parse_plan(text).plan, ids, t.task_type, t.pddl_params)
                ours = goal_conditions(sim, t.task_type, t.pddl_params, "alfred")
                theirs = judge(thor_metadata(sim), env_marks(sim))
                key = f"{reach}/{name}"
                cases[key] += 1
                success[key] += ours.success
                rules[key] += ours.success != goal_conditions(sim, t.task_type, t.pddl_params, "exact").success
                if (ours.satisfied, ours.total) == theirs:
                    agree[key] += 1
                else:
                    disagree.append({"trial": f"{t.split}/{t.trial_id}", "task": t.task, "case": key,
                                     "roblm": [ours.satisfied, ours.total], "alfred": list(theirs)})
    save("judge_differential", {
        "trajectories": len(trajs), "cases": sum(cases.values()), "agree": sum(agree.values()),
        "disagree": disagree, "exact_rules_would_differ": sum(rules.values()),
        "by_case": {k: {"n": cases[k], "agree": agree[k], "success": success[k], "exact_differs": rules[k]}
                    for k in sorted(cases)},
        "seconds": round(time.time() - t0, 1)})


if __name__ == "__main__":
    main()
