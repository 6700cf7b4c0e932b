"""Generation actors on a GPU against the CPUs, in one run, and a sweep through a GPU actor (issue 26), for a lent
GPU window: `python benchmarks/gpu_actors.py` (about 6 minutes on a GPU machine of 16 cores).

1. Plans/s of one planner actor (roblm's PlannerWorker on Ray: the model loaded once, `--batch-size` B) at B = 1,
   2, 4, ..., 256 over the same BENCH_PROMPTS valid_unseen prompts: an actor with one GPU, and an actor on the
   CPUs (its threads: every core but two; CUDA hidden from it), in the same run.
2. One sweep (greedy, constrained, feasible N=8 on valid_seen) as `jobs/eval.py --sweep` with a GPU planner
   actor and again with a CPU one: wall time, and whether the rows are the same.

Without a GPU (here) the GPU half is left out and the rest runs, which is how the script is checked
(BENCH_BATCHES=1,8 BENCH_PROMPTS=32 BENCH_SWEEP=0 for a short check). ROBLM_DATA / ROBLM_CHECKPOINT, else
results/bench/{data,model-none} (made if missing). Writes benchmarks/results/gpu_actors.json."""
from __future__ import annotations

import os
import shutil
import subprocess
import sys
import time
from dataclasses import replace
from pathlib import Path

import yaml

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from benchmarks.common import ALFRED, ROOT, save  # noqa: E402
from benchmarks.sweep_bench import CKPT, DATA, ensure_inputs, stable  # noqa: E402

BATCHES = [int(b) for b in os.environ.get("BENCH_BATCHES", "1,2,4,8,16,32,64,128,256").split(",")]
PROMPTS = int(os.environ.get("BENCH_PROMPTS", 512))
SWEEP = os.environ.get("BENCH_SWEEP", "1") == "1"
WORK = ROOT / "results" / "bench" / "gpu_actors"
THREADS = max(1, (os.cpu_count() or 2) - 2)


def actor_rates(device: str, rows: list[dict]) -> dict:
    """Plans/s of one planner actor on `device` at each batch size (a warm-up batch first, not counted)."""
    import ray
    from roblm.eval.config import EvalConfig
    from roblm.eval.workers import SweepWorker
    base = EvalConfig(data=str(DATA), alfred=str(ALFRED), layouts=str(ALFRED / "layouts"), checkpoint=str(CKPT),
                      splits=("valid_unseen",), simulate=False)
    opts = ({"num_gpus": 1, "num_cpus": 1} if device == "cuda" else
            {"num_cpus": THREADS, "runtime_env": {"env_vars": {"CUDA_VISIBLE_DEVICES": ""}}})
    actor = ray.remote(SweepWorker).options(**opts).remote("planner", {}, THREADS if device == "cpu" else None)
    out = {}
    for b in BATCHES:
        key = f"batch-{b}"
        ray.get(actor.ensure.remote(key, replace(base, batch_size=b)))
        ray.get(actor.call.remote(key, "plan", rows[:b]))   # warm-up: kernels, allocator (another request)
        t = time.perf_counter()
        planned = ray.get(actor.call.remote(key, "plan", rows))
        wall = time.perf_counter() - t
        gen = sum(p.seconds * len(p.texts) for p in planned)
        out[str(b)] = {"plans_per_s": round(len(rows) / wall, 1), "generation_s": round(gen, 2),
                       "wall_s": round(wall, 2)}
        print(device, b, out[str(b)], flush=True)
    ray.kill(actor)
    return out


def sweep(gpus: float) -> dict:
    """The three decodings on valid_seen as one sweep, its planner actor with `gpus` GPUs."""
    name = "gpu" if gpus else "cpu"
    base = {"data": str(DATA), "alfred": str(ALFRED), "checkpoint": str(CKPT), "splits": "valid_seen",
            "gpus_per_actor": gpus, "generation_threads": 1 if gpus else THREADS}
    runs = [{"run_id": f"{name}-greedy"}, {"run_id": f"{name}-constrained", "constrained": True},
            {"run_id": f"{name}-feasible8", "decoding": "sample", "candidates": 8, "select": "feasible",
             "constrained": True}]
    path = WORK / f"{name}.yaml"
    path.write_text(yaml.safe_dump({"name": name, "base": base, "runs": runs}))
    t = time.perf_counter()
    r = subprocess.run([sys.executable, "jobs/eval.py", "--sweep", str(path), "--out", str(WORK / name),
                        "--no-progress"], cwd=ROOT, capture_output=True, text=True)
    if r.returncode != 0:
        return {"error": r.stderr[-2000:]}
    return {"wall_s": round(time.perf_counter() - t, 1), "runs": [x["run_id"] for x in runs]}


def main() -> None:
    import pandas as pd
    import ray
    import torch
    ensure_inputs()
    shutil.rmtree(WORK, ignore_errors=True)
    WORK.mkdir(parents=True)
    gpu = torch.cuda.is_available()
    rows = pd.read_parquet(DATA / "valid_unseen.parquet").head(PROMPTS).to_dict("records")
    ray.init(include_dashboard=False, log_to_driver=False)
    result = {"gpu": torch.cuda.get_device_name(0) if gpu else None, "torch": torch.__version__,
              "prompts": len(rows), "cpu_threads": THREADS, "batches": BATCHES,
              "plans_per_s": {"cpu": actor_rates("cpu", rows)}}
    if gpu:
        result["plans_per_s"]["cuda"] = actor_rates("cuda", rows)
        result["gpu_over_cpu"] = {b: round(result["plans_per_s"]["cuda"][b]["plans_per_s"] /
                                           result["plans_per_s"]["cpu"][b]["plans_per_s"], 2)
                                  for b in result["plans_per_s"]["cpu"]}
    ray.shutdown()
    if SWEEP:
        result["sweep"] = {"cpu": sweep(0.0)}
        if gpu:
            result["sweep"]["gpu"] = sweep(1.0)
            same = {}
            for kind in ("greedy", "constrained", "feasible8"):
                a, b = stable(WORK / "cpu" / f"cpu-{kind}"), stable(WORK / "gpu" / f"gpu-{kind}")
                cols = ["generated", "success"]
                same[kind] = round(float((a[cols].values == b[cols].values).all(axis=1).mean()), 4)
            result["sweep"]["rows_equal_share"] = same
    result["note"] = None if gpu else "no GPU on this machine: the CPU half only"
    save("gpu_actors" if gpu else "gpu_actors_cpu_check", result)


if __name__ == "__main__":
    main()
