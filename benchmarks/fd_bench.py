"""Fast Downward baseline on valid_seen + valid_unseen: problems solved per second on this machine, next to the
paper's 2.9/s (an RTX-equipped desktop), with the mean and 95th percentile per problem."""
from __future__ import annotations

import os
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from benchmarks.common import ALFRED, save  # noqa: E402
from roblm.eval.config import EvalConfig  # noqa: E402
from roblm.eval.execute import run_local  # noqa: E402

PAPER_PROBLEMS_PER_S = 2.9


def main() -> None:
    workers = int(os.environ.get("FD_WORKERS", os.cpu_count() or 1))
    out = Path(os.environ.get("FD_OUT") or tempfile.mkdtemp(prefix="fd-bench-"))
    # the validator takes seconds a problem: 0 leaves it out (the speed figure), N checks N plans per task type
    per_type = int(os.environ.get("FD_VALIDATE_PER_TYPE", 10))
    # `roblm baseline`'s preset of the evaluation core
    cfg = EvalConfig(data=os.environ.get("ROBLM_DATA"), alfred=str(ALFRED), layouts=str(ALFRED / "layouts"),
                     planner="fd", per_trajectory=True, fd_time_limit=30.0, fd_validate=per_type > 0,
                     validate_per_type=per_type, shard_size=8, reach=os.environ.get("FD_REACH", "visible"))
    info = run_local(cfg, out.parent, out.name, workers=workers, progress=True)
    s = info.summary
    solve_s = s["provenance"]["timings"]["shards_s"]   # solving, validating and simulating; not loading
    solved = s["status"].get("solved", 0)
    result = {
        "reach": cfg.reach, "splits": list(cfg.splits), "problems": s["problems"], "workers": workers,
        "time_limit_s": cfg.fd_time_limit, "search": cfg.fd_search, "validated_per_task_type": per_type or "off",
        "validator_checked": s["validator_checked"], "validator_no_verdict": s["validator_no_verdict"],
        "status": s["status"], "solved_rate": s["solved_rate"], "solved_reach_goal": s["solved_reach_goal"],
        "validator_simulator_agreement": s["validator_simulator_agreement"],
        "seconds_per_problem_mean": s["seconds_mean"], "seconds_per_problem_p95": s["seconds_p95"],
        # end to end: FD, plan conversion, the validator and the simulator, over `workers` processes
        "problems_per_s_pipeline": round(s["problems"] / solve_s, 3) if solve_s else None,
        "solved_per_s_pipeline": round(solved / solve_s, 3) if solve_s else None,
        # FD alone (translate + search), as the paper times it
        "problems_per_s_fd_only": round(workers / s["seconds_mean"], 3) if s["seconds_mean"] else None,
        "paper_problems_per_s": PAPER_PROBLEMS_PER_S,
        "ratio_fd_only_to_paper": round(workers / s["seconds_mean"] / PAPER_PROBLEMS_PER_S, 2) if s["seconds_mean"] else None,
        "by_split": {k: {m: v[m] for m in ("n", "action_acc", "argument_acc", "full_acc", "success")}
                     for k, v in s["by_split"].items()},
        "not_solved": s["not_solved"], "sim_failures": s["sim_failures"], "disagreements": s["disagreements"],
        "results": str(out),
    }
    save("fd" if cfg.reach == "visible" else f"fd_{cfg.reach}", result)


if __name__ == "__main__":
    main()
