"""Warm planners between jobs (`--keep-actors`): seconds from `ray.init` to the first finished shard of a cold job
(its actors start, import torch, load the model and the trajectories) and of the same job again (the actors the
first left), on one local Ray head started here (`cluster/local.sh start`); then a third job with another decoding
of the same checkpoint. Rows of the cold and warm jobs are compared.

    python benchmarks/warm_bench.py           # ROBLM_DATA / ROBLM_CHECKPOINT, else results/bench/{data,model-none}"""
from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pandas as pd

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from benchmarks.common import ALFRED, ROOT, save  # noqa: E402
from benchmarks.sweep_bench import CKPT, DATA, ensure_inputs, stable  # noqa: E402

WORK = ROOT / "results" / "bench" / "warm"
PORT, DASH = "6390", "8290"


def job(run_id: str, env: dict, *extra) -> dict:
    r = subprocess.run([sys.executable, "jobs/eval.py", "--data", DATA, "--alfred", ALFRED, "--checkpoint", CKPT,
                        "--splits", "valid_seen", "--keep-actors", "10", "--out", WORK, "--run-id", run_id,
                        "--no-progress", *extra], cwd=ROOT, env=env, capture_output=True, text=True)
    if r.returncode != 0:
        raise SystemExit(f"{run_id}: {r.stderr[-3000:]}")
    t = json.loads(r.stdout)["timings"]
    return {"ray_init_s": t["ray_init_s"], "first_shard_s": t["first_shard_s"],
            "init_to_first_shard_s": round(t["ray_init_s"] + t["first_shard_s"], 2), "actors_s": t["actors_s"],
            "reused_actors": t["reused_actors"], "kept_actors": t["kept_actors"], "shards_s": t["shards_s"]}


def main() -> None:
    ensure_inputs()
    shutil.rmtree(WORK, ignore_errors=True)
    WORK.mkdir(parents=True)
    env = {**os.environ, "RAY_PORT": PORT, "RAY_DASHBOARD_PORT": DASH, "RAY_NUM_CPUS": "2",
           "PATH": f"{Path(sys.executable).parent}:{os.environ['PATH']}"}
    subprocess.run(["bash", "cluster/local.sh", "start"], cwd=ROOT, env=env, check=True, capture_output=True)
    try:
        env["RAY_ADDRESS"] = f"127.0.0.1:{PORT}"
        cold = job("cold", env)
        warm = job("warm", env)
        other = job("constrained", env, "--constrained")
    finally:
        subprocess.run(["bash", "cluster/local.sh", "stop"], cwd=ROOT, env=env, capture_output=True)
    same = bool(stable(WORK / "cold").equals(stable(WORK / "warm")))
    save("warm", {"split": "valid_seen", "rows": int(len(pd.read_parquet(WORK / "cold" / "samples"))),
                  "cold": cold, "warm": warm, "warm_other_decoding": other, "rows_identical": same,
                  "speedup_to_first_shard": round(cold["init_to_first_shard_s"] / warm["init_to_first_shard_s"], 2),
                  "checkpoint": str(CKPT)})


if __name__ == "__main__":
    main()
