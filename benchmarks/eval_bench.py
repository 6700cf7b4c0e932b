"""Distributed evaluation, both validation splits (1641 annotations), offline model, no context, greedy, with
simulation: wall time with 1 worker (one generation + one simulator actor, pinned to one core) and with 2 workers
(two of each, two cores), and the same run with --planner fd. Each run is `python jobs/eval.py` on a local Ray."""
from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pandas as pd

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from benchmarks.common import ALFRED, ROOT, save  # noqa: E402

DATA = os.environ.get("ROBLM_DATA", str(ROOT / "results" / "demo" / "data"))
CKPT = os.environ.get("ROBLM_CHECKPOINT", str(ROOT / "results" / "demo" / "model-none"))
PAPER_PLANS_PER_S = 1.0
FD = ["--planner", "fd", "--simulator-actors", "2", "--shard-size", "16", "--ray-num-cpus", "2"]


def job(out: Path, run_id: str, cores: str, extra: list[str]) -> dict:
    """One `jobs/eval.py` run, its Ray instance and actors confined to `cores` (taskset)."""
    cmd = ["taskset", "-c", cores, sys.executable, str(ROOT / "jobs" / "eval.py"), "--data", DATA,
           "--alfred", str(ALFRED), "--out", str(out), "--run-id", run_id, *extra]
    env = {k: v for k, v in os.environ.items() if k != "RAY_ADDRESS"}
    t0 = time.perf_counter()
    subprocess.run(cmd, check=True, env=env, cwd=ROOT, stdout=subprocess.DEVNULL)
    wall = time.perf_counter() - t0
    s = json.loads((out / run_id / "summary.json").read_text())
    df = pd.concat([pd.read_parquet(f) for f in sorted((out / run_id / "samples").glob("*.parquet"))])
    return {"wall_s": round(wall, 1), "job_s": s["seconds"], "rows": s["rows"], "error_rows": int(df["error"].notna().sum()),
            "plans_per_s": round(s["rows"] / wall, 1), **{k: s[k] for k in ("valid_seen", "valid_unseen") if k in s}}


def rows(out: Path, run_id: str) -> pd.DataFrame:
    df = pd.concat([pd.read_parquet(f) for f in sorted((out / run_id / "samples").glob("*.parquet"))])
    keep = ["split", "trial_id", "annotation", "generated", "success", "goal_fraction", "action_acc", "argument_acc"]
    return df[keep].sort_values(["split", "trial_id", "annotation"]).reset_index(drop=True)


def main() -> None:
    out = Path(tempfile.mkdtemp(prefix="eval-bench-"))
    parts = os.environ.get("BENCH_PARTS", "roblm,fd").split(",")
    previous = ROOT / "benchmarks" / "results" / "eval.json"
    if "roblm" not in parts:   # only the FD run: keep the RobLM figures of the last full run
        old = json.loads(previous.read_text())
        old["fd_two_workers"] = job(out, "fd", "0,1", FD)
        old.pop("machine", None)
        save("eval", old)
        return
    roblm = ["--planner", "roblm", "--checkpoint", CKPT, "--shard-size", "64"]
    one = job(out, "w1", "0", roblm + ["--generation-actors", "1", "--simulator-actors", "1", "--ray-num-cpus", "2"])
    two = job(out, "w2", "0,1", roblm + ["--generation-actors", "2", "--simulator-actors", "2", "--ray-num-cpus", "4"])
    same = rows(out, "w1").equals(rows(out, "w2"))
    fd = job(out, "fd", "0,1", FD) if "fd" in parts else None
    save("eval", {
        "annotations": one["rows"], "checkpoint": CKPT, "context": "none", "decoding": "greedy", "simulate": True,
        "one_worker": one, "two_workers": two, "speedup_1_to_2": round(one["wall_s"] / two["wall_s"], 2),
        "identical_rows_1_vs_2": same, "fd_two_workers": fd,
        "paper_plans_per_s": PAPER_PLANS_PER_S,
        "paper_minutes_for_1641": round(one["rows"] / PAPER_PLANS_PER_S / 60, 1),
        "note": "wall_s: process start to exit (Ray start, actors loading model and trajectories, all shards).",
    })
    shutil.rmtree(out, ignore_errors=True)


if __name__ == "__main__":
    main()
