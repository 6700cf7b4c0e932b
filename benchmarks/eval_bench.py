"""Distributed evaluation, both validation splits (1641 annotations), offline model, no context, greedy, with
simulation, with 1 worker (one generation + one simulator actor, all of Ray pinned to one core) and with 2 workers
(two of each, two cores); and the same run with --planner fd.

Each RobLM configuration runs twice: `python jobs/eval.py` starting its own local Ray ("fresh": what a user's
first command pays, Ray's start included), and the job against a Ray head already running on the same cores
("cluster": what `ray job submit` to a running cluster pays). Reported per run: wall time of the job process,
and its phases (ray.init, actors ready, shards). And the ceiling of the machine for the same work without Ray:
one process on one core against one process per split on each core."""
from __future__ import annotations

import json
import os
import secrets
import shutil
import socket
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
FD = ["--planner", "fd", "--planner-actors", "2", "--simulator-actors", "1", "--shard-size", "16", "--ray-num-cpus", "3"]
FD_ONE = ["--planner", "fd", "--planner-actors", "1", "--simulator-actors", "1", "--shard-size", "16", "--ray-num-cpus", "2"]
FD_PROBLEMS = 506   # trajectories of valid_seen + valid_unseen: one problem each, its annotations share the plan
ROBLM = ["--planner", "roblm", "--checkpoint", CKPT, "--shard-size", "64"]
WORKERS = {1: ("0", ["--planner-actors", "1", "--simulator-actors", "1"]),
           2: ("0,1", ["--planner-actors", "2", "--simulator-actors", "2"])}


def _env() -> dict:
    return {k: v for k, v in os.environ.items() if k != "RAY_ADDRESS"}


def job(out: Path, run_id: str, cores: str, extra: list[str], env: dict | None = None) -> dict:
    """One `jobs/eval.py` run, confined to `cores` (taskset); its wall time, phases and figures."""
    cmd = ["taskset", "-c", cores, sys.executable, str(ROOT / "jobs" / "eval.py"), "--data", DATA,
           "--alfred", str(ALFRED), "--out", str(out), "--run-id", run_id, *extra]
    t0 = time.perf_counter()
    subprocess.run(cmd, check=True, env=env or _env(), cwd=ROOT, stdout=subprocess.DEVNULL)
    wall = time.perf_counter() - t0
    s = json.loads((out / run_id / "summary.json").read_text())
    df = pd.concat([pd.read_parquet(f) for f in sorted((out / run_id / "samples").glob("*.parquet"))])
    timings = s["provenance"]["timings"]
    return {"wall_s": round(wall, 1), "job_s": round(sum(timings.get(k, 0) for k in ("ray_init_s", "actors_s", "shards_s")), 2), **timings, "rows": s["rows"],
            "error_rows": int(df["error"].notna().sum()), "plans_per_s": round(s["rows"] / wall, 1),
            **{k: {m: v[m] for m in ("action_acc", "argument_acc", "full_acc", "success")}
               for k, v in s["by_split"].items()}}


def on_cluster(out: Path, run_id: str, cores: str, cpus: int, extra: list[str]) -> dict:
    """The job against a Ray head started beforehand on the same cores (its start-up not in the figures)."""
    tmp = Path(tempfile.mkdtemp(prefix="ray-bench-"))
    token = tmp / "auth_token"   # Ray >= 2.61 authenticates clients with a token
    token.write_text(secrets.token_hex(32))
    token.chmod(0o600)
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    env = {**_env(), "RAY_AUTH_TOKEN_PATH": str(token), "RAY_TMPDIR": str(tmp)}
    subprocess.run(["taskset", "-c", cores, "ray", "start", "--head", f"--port={port}", f"--num-cpus={cpus}",
                    "--include-dashboard=false", "--disable-usage-stats", f"--temp-dir={tmp}"],
                   check=True, capture_output=True, env=env)
    try:
        time.sleep(3)   # let the head's start-up work settle before the clock starts
        return job(out, run_id, cores, extra, env | {"RAY_ADDRESS": f"127.0.0.1:{port}"})
    finally:
        subprocess.run(["ray", "stop", "--force"], capture_output=True, env=env)
        shutil.rmtree(tmp, ignore_errors=True)


def without_ray(out: Path) -> dict:
    """The ceiling of this machine for the same work: `jobs/eval.py --local` (no Ray) on both splits on one core,
    against one such process per split on each of the two cores at once."""
    base = [sys.executable, str(ROOT / "jobs" / "eval.py"), "--data", DATA, "--alfred", str(ALFRED), "--out", str(out),
            "--local", *ROBLM]
    t0 = time.perf_counter()
    subprocess.run(["taskset", "-c", "0", *base, "--run-id", "local1"], check=True, env=_env(), cwd=ROOT,
                   stdout=subprocess.DEVNULL)
    one = time.perf_counter() - t0
    t0 = time.perf_counter()
    procs = [subprocess.Popen(["taskset", "-c", str(core), *base, "--splits", split, "--run-id", f"local2-{split}"],
                              env=_env(), cwd=ROOT, stdout=subprocess.DEVNULL)
             for core, split in enumerate(("valid_seen", "valid_unseen"))]
    if any(p.wait() for p in procs):
        raise RuntimeError("a --local run failed")
    two = time.perf_counter() - t0
    return {"one_core_s": round(one, 1), "two_cores_s": round(two, 1), "speedup": round(one / two, 2)}


def rows(out: Path, run_id: str) -> pd.DataFrame:
    df = pd.concat([pd.read_parquet(f) for f in sorted((out / run_id / "samples").glob("*.parquet"))])
    keep = ["split", "trial_id", "annotation", "generated", "success", "goal_fraction", "action_acc", "argument_acc"]
    return df[keep].sort_values(["split", "trial_id", "annotation"]).reset_index(drop=True)


def ratio(a: dict, b: dict, key: str) -> float:
    return round(a[key] / b[key], 2)


def main() -> None:
    out = Path(tempfile.mkdtemp(prefix="eval-bench-"))
    parts = os.environ.get("BENCH_PARTS", "roblm,fd").split(",")
    previous = ROOT / "benchmarks" / "results" / "eval.json"
    if "roblm" not in parts:   # only the FD runs: keep the RobLM figures of the last full run
        old = json.loads(previous.read_text())
        old["fd_two_workers"] = job(out, "fd", "0,1", FD)
        # FD's scaling: one solver actor on one core against two on two (a simulator actor beside them)
        old["fd_one_worker"] = job(out, "fd1", "0", FD_ONE)
        for k in ("fd_one_worker", "fd_two_workers"):
            old[k]["problems_per_s_shards"] = round(FD_PROBLEMS / old[k]["shards_s"], 2)
        old["fd_speedup_1_to_2"] = {"wall": ratio(old["fd_one_worker"], old["fd_two_workers"], "wall_s"),
                                    "shards": ratio(old["fd_one_worker"], old["fd_two_workers"], "shards_s")}
        old.pop("machine", None)
        save("eval", old)
        return
    runs: dict = {}
    for n, (cores, extra) in WORKERS.items():
        runs[f"fresh_{n}"] = job(out, f"fresh{n}", cores, ROBLM + extra + ["--ray-num-cpus", str(2 * n)])
        runs[f"cluster_{n}"] = on_cluster(out, f"cluster{n}", cores, 2 * n, ROBLM + extra)
    same = all(rows(out, "fresh1").equals(rows(out, r)) for r in ("fresh2", "cluster1", "cluster2"))
    ceiling = without_ray(out)
    fd = job(out, "fd", "0,1", FD) if "fd" in parts else None
    one, two = runs["fresh_1"], runs["fresh_2"]
    save("eval", {
        "annotations": one["rows"], "checkpoint": CKPT, "context": "none", "decoding": "greedy", "simulate": True,
        "runs": runs,
        "speedup_1_to_2": {
            "fresh_wall": ratio(one, two, "wall_s"), "fresh_shards": ratio(one, two, "shards_s"),
            "cluster_job": ratio(runs["cluster_1"], runs["cluster_2"], "job_s"),
            "cluster_shards": ratio(runs["cluster_1"], runs["cluster_2"], "shards_s")},
        "identical_rows_all_runs": same, "without_ray": ceiling, "fd_two_workers": fd,
        "paper_plans_per_s": PAPER_PLANS_PER_S,
        "paper_minutes_for_1641": round(one["rows"] / PAPER_PLANS_PER_S / 60, 1),
        "note": "wall_s: job process start to exit; job_s: the job's phases summed (ray.init, actors, shards); ray_init_s, actors_s "
                "(actors created until all have loaded model / trajectories), shards_s (all shards written).",
    })
    shutil.rmtree(out, ignore_errors=True)


if __name__ == "__main__":
    main()
