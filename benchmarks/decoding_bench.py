"""Throughput and figures of the decodings that use the simulator, against greedy, in one run: the same
checkpoint, split and machine; `python jobs/eval.py` end to end (its own local Ray: one generation actor, one
simulator actor, two cores), and the job's shards phase alone.

Usage: ROBLM_DATA=<prepare out> ROBLM_CHECKPOINT=<ckpt> [ROBLM_ENSEMBLE=<ckpt,ckpt>] [SPLIT=valid_seen]
[MODES="greedy feasible8 ..."] python benchmarks/decoding_bench.py  → benchmarks/results/decoding_<name>.json (NAME=, default the checkpoint's).
A mode ending in `+transformers` runs it with `--decoder transformers` (transformers' generate, one model call per
token) instead of roblm's loop."""
from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from benchmarks.common import ALFRED, ROOT, save  # noqa: E402

DATA = os.environ.get("ROBLM_DATA", str(ROOT / "results" / "demo" / "data"))
CKPT = os.environ.get("ROBLM_CHECKPOINT", str(ROOT / "results" / "demo" / "model-none"))
ENSEMBLE = os.environ.get("ROBLM_ENSEMBLE", "")   # jobs/eval.py --ensemble: more checkpoints decoding with CKPT
SPLIT = os.environ.get("SPLIT", "valid_seen")
MODES = {
    "greedy": [],
    "constrained": ["--constrained"],
    "feasible8": ["--decoding", "sample", "--candidates", "8", "--select", "feasible", "--constrained"],
    "feasible8_replan2": ["--decoding", "sample", "--candidates", "8", "--select", "feasible", "--constrained",
                          "--replan", "2"],
    "replan2": ["--constrained", "--replan", "2"],
    "greedy_first8": ["--decoding", "sample", "--candidates", "8", "--select", "feasible", "--greedy-first",
                      "--constrained"],
    "greedy_first8_replan2": ["--decoding", "sample", "--candidates", "8", "--select", "feasible", "--greedy-first",
                              "--constrained", "--replan", "2"],
}


def run(out: Path, mode: str) -> dict:
    cmd = [sys.executable, str(ROOT / "jobs" / "eval.py"), "--data", DATA, "--alfred", str(ALFRED), "--checkpoint",
           CKPT, "--splits", SPLIT, "--out", str(out), "--run-id", mode, "--planner-actors", "1",
           "--simulator-actors", "1", "--ray-num-cpus", "2", *MODES[mode.removesuffix("+transformers")]]
    if ENSEMBLE:
        cmd += ["--ensemble", ENSEMBLE]
    if mode.endswith("+transformers"):
        cmd += ["--decoder", "transformers"]
    env = {k: v for k, v in os.environ.items() if k != "RAY_ADDRESS"}
    t0 = time.perf_counter()
    subprocess.run(cmd, check=True, env=env, cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    wall = time.perf_counter() - t0
    s = json.loads((out / mode / "summary.json").read_text())
    t = s["provenance"]["timings"]
    b = s["by_split"][SPLIT]
    return {"rows": s["rows"], "errors": s["errors"], "wall_s": round(wall, 1), "shards_s": t["shards_s"],
            "samples_per_s": round(s["rows"] / wall, 2), "samples_per_s_shards": round(s["rows"] / t["shards_s"], 2),
            "exact_match_micro": b["micro"]["full_acc"], "success_micro": b["micro"].get("success"),
            "mean_over_task_types": {k: b["mean_over_task_types"][k] for k in ("action_acc", "argument_acc",
                                                                                  "full_acc", "success")},
            "replanning": b.get("replanning")}


def main() -> None:
    modes = os.environ.get("MODES", "greedy feasible8 feasible8_replan2").split()
    out = Path(tempfile.mkdtemp(prefix="decoding-bench-"))
    res = {m: run(out, m) for m in modes}
    if "greedy" in res:
        for m in modes:
            res[m]["time_vs_greedy"] = round(res[m]["wall_s"] / res["greedy"]["wall_s"], 2)
    save("decoding_" + os.environ.get("NAME", Path(CKPT).name), {"checkpoint": CKPT, "ensemble": ENSEMBLE, "split": SPLIT, "runs": res,
                                                                  "runs_dir": str(out)})


if __name__ == "__main__":
    main()
