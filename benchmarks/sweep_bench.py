"""One model's six decodings on both validation splits: twelve separate `jobs/eval.py` jobs (each its own local Ray)
against one `jobs/eval.py --sweep` of the same twelve configurations, in one run on this machine; wall time, and
whether every configuration's rows are identical.

    python benchmarks/sweep_bench.py          # ROBLM_DATA / ROBLM_CHECKPOINT, else results/bench/{data,model-none}

The data and a tiny no-context model are kept under results/bench/ (made if missing: `roblm prepare`, 5 minutes
of `roblm train`), so the figures can be made again; runs go to results/bench/sweep/."""
from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import yaml

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from benchmarks.common import ALFRED, ROOT, save  # noqa: E402

BENCH = ROOT / "results" / "bench"
DATA = Path(os.environ.get("ROBLM_DATA", BENCH / "data"))
CKPT = Path(os.environ.get("ROBLM_CHECKPOINT", BENCH / "model-none"))
WORK = BENCH / "sweep"
SPLITS = ("valid_seen", "valid_unseen")
DECODINGS = {   # as benchmarks/decoding_bench.py runs them
    "greedy": {},
    "constrained": {"constrained": True},
    "feasible8": {"decoding": "sample", "candidates": 8, "select": "feasible", "constrained": True},
    "replan2": {"constrained": True, "replan": 2},
    "greedy_first8": {"decoding": "sample", "candidates": 8, "select": "feasible", "greedy_first": True,
                      "constrained": True},
    "greedy_first8_replan2": {"decoding": "sample", "candidates": 8, "select": "feasible", "greedy_first": True,
                              "constrained": True, "replan": 2},
}
VOLATILE = ["gen_seconds", "sim_seconds", "shard_seconds", "select_seconds", "replan_seconds", "llm_seconds",
            "run_id", "traceback"]
KEY = ["split", "trial_id", "annotation", "sample"]


def ensure_inputs() -> None:
    py = [sys.executable, "-m", "roblm.cli"]
    if not (DATA / "valid_seen.parquet").is_file():
        subprocess.run([*py, "prepare", "--alfred", ALFRED, "--out", DATA, "--no-progress"], check=True, cwd=ROOT)
    if not (CKPT / "model.safetensors").is_file():
        subprocess.run([*py, "train", "--data", DATA, "--out", CKPT, "--context", "none", "--model-config", "tiny",
                        "--max-minutes", "5", "--no-progress"], check=True, cwd=ROOT)


def flags(opts: dict) -> list[str]:
    out = []
    for k, v in opts.items():
        name = "--" + k.replace("_", "-")
        out += [name] if v is True else [name, str(v)]
    return out


def stable(run_dir: Path) -> pd.DataFrame:
    df = pd.read_parquet(run_dir / "samples")
    return df.drop(columns=[c for c in VOLATILE if c in df]).sort_values(KEY).reset_index(drop=True).astype(str)


def main() -> None:
    ensure_inputs()
    shutil.rmtree(WORK, ignore_errors=True)
    WORK.mkdir(parents=True)
    base = {"data": str(DATA), "alfred": str(ALFRED), "checkpoint": str(CKPT)}
    configs = [(f"{name}-{split}", {**opts, "splits": split}) for name, opts in DECODINGS.items() for split in SPLITS]
    job = [sys.executable, "jobs/eval.py"]
    separate, t0 = {}, time.perf_counter()
    for run_id, opts in configs:
        t = time.perf_counter()
        r = subprocess.run([*job, *flags(base | opts), "--out", WORK / "separate", "--run-id", run_id,
                            "--no-progress"], cwd=ROOT, capture_output=True, text=True)
        if r.returncode != 0:
            raise SystemExit(f"{run_id}: {r.stderr[-2000:]}")
        separate[run_id] = {"wall_s": round(time.perf_counter() - t, 1), **json.loads(r.stdout)["timings"]}
        print(run_id, separate[run_id], flush=True)
    separate_s = time.perf_counter() - t0
    sweep_file = WORK / "decodings.yaml"
    sweep_file.write_text(yaml.safe_dump({"name": "decodings", "base": base,
                                          "runs": [opts | {"run_id": rid} for rid, opts in configs]}))
    t = time.perf_counter()
    r = subprocess.run([*job, "--sweep", sweep_file, "--out", WORK / "sweep", "--no-progress"], cwd=ROOT,
                       capture_output=True, text=True)
    sweep_s = time.perf_counter() - t
    if r.returncode != 0:
        raise SystemExit(f"sweep: {r.stderr[-3000:]}")
    index = json.loads((WORK / "sweep" / "sweep-decodings" / "sweep.json").read_text())
    same = {}
    for run_id, _ in configs:
        a, b = stable(WORK / "separate" / run_id), stable(WORK / "sweep" / run_id)
        same[run_id] = bool(len(a) == len(b) and a.equals(b))
    save("sweep", {
        "configurations": len(configs), "decodings": list(DECODINGS), "splits": list(SPLITS),
        "separate_jobs_wall_s": round(separate_s, 1), "sweep_wall_s": round(sweep_s, 1),
        "sweep_over_separate": round(sweep_s / separate_s, 3), "rows_identical": same,
        "all_rows_identical": all(same.values()), "rows": {x["run_id"]: x["rows"] for x in index["runs"]},
        "separate": separate, "checkpoint": str(CKPT), "data": str(DATA)})


if __name__ == "__main__":
    main()
