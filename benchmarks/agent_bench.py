"""Closed-loop evaluation through `jobs/eval.py` on a local Ray: episodes per second with the expert agent (both
dialects) and with an llm agent behind `transformers serve` (a tiny RobLM checkpoint: its answers are short, so
this measures roblm's loop and the server's round trips, not a real model's speed).

    python benchmarks/agent_bench.py        # the sample: prepared and a tiny model trained if missing

The data and checkpoint are kept under results/bench/llm/ (benchmarks/llm_bench.py makes the same ones)."""
from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from benchmarks.common import ALFRED, ROOT, save  # noqa: E402
from benchmarks.llm_bench import WORK, data_and_checkpoint  # noqa: E402
from benchmarks.servers import Served  # noqa: E402

RUNS = WORK / "agent-runs"


def job(name: str, data: Path, extra: list[str]) -> dict:
    """One jobs/eval.py run (its own local Ray, 2 CPUs), timed from the command's start to its exit."""
    run_id = f"{name}-{int(time.time() * 1000)}"
    args = [sys.executable, str(ROOT / "jobs" / "eval.py"), "--data", str(data), "--alfred", str(ALFRED / "sample"),
            "--layouts", str(ALFRED / "layouts"), "--loop", "step", "--out", str(RUNS), "--run-id", run_id,
            "--ray-num-cpus", "2", "--no-progress", *extra]
    env = {k: v for k, v in os.environ.items() if k != "RAY_ADDRESS"}
    t0 = time.perf_counter()
    r = subprocess.run(args, capture_output=True, text=True, env=env)
    wall = time.perf_counter() - t0
    if r.returncode != 0:
        raise SystemExit(f"{name}: jobs/eval.py exited {r.returncode}: {r.stderr[-2000:]}")
    df = pd.read_parquet(RUNS / run_id / "samples")
    return {"episodes": len(df), "errors": int(df.error.notna().sum()), "steps": int(df.steps.sum()),
            "success": round(float(df.success.fillna(False).mean()), 4), "job_seconds": round(wall, 2),
            "episodes_per_s": round(len(df) / wall, 2), "steps_per_s": round(df.steps.sum() / wall, 1)}


def main() -> None:
    data, ckpt = data_and_checkpoint()
    out = {"note": "wall time of the whole job (Ray start, actors, episodes, aggregation), the sample's validation "
                   "annotations"}
    for dialect in ("roblm", "alfworld"):
        out[f"expert_{dialect}"] = job(f"expert-{dialect}", data, ["--planner", "expert", "--dialect", dialect])
    # the tiny model reads 768 tokens, prompt and answer: short instructions, the last turn of the history
    rules = WORK / "agent-rules.txt"
    rules.write_text("Act. think: first, then the step.\n")
    server = Served(ckpt, WORK / "serve-agent.log")
    server.start()
    try:
        for concurrency in (1, 8):
            out[f"llm_roblm_concurrency{concurrency}"] = job(f"llm-{concurrency}", data, [
                "--planner", "llm", "--endpoint", server.endpoint, "--llm-model", str(ckpt), "--llm-api",
                "completions", "--llm-cache", "off", "--max-new-tokens", "24", "--max-steps", "10",
                "--agent-template", str(rules), "--agent-turns", "1",
                "--concurrency", str(concurrency), "--planner-actors", "1", "--simulator-actors", "1"])
    finally:
        server.stop()
    save("agent_bench", out)


if __name__ == "__main__":
    main()
