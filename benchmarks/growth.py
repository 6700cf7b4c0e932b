"""Growth: one planner over about 1k, 10k and 100k sample rows, each one `jobs/eval.py` job on a local Ray:
seconds per row, and the peak resident memory of the driver and of each actor kind (`peak_rss_mb` in the job's
timings). Writes benchmarks/results/growth.json and docs/img/growth.png.

    python benchmarks/growth.py        # ROBLM_DATA, else results/bench/data (made if missing)
    GROWTH_REPEAT=1 python benchmarks/growth.py   # each size once (default: twice, interleaved; the faster kept)

The planner is a class from outside (`--planner benchmarks.growth:ReplayPlanner`, run in a planner actor) that
gives five plans per sample: the ground truth and four corruptions of it, each a row scored and simulated; so the
train split's 19,970 annotations make 99,850 rows. Its work is a lookup: the figures are the pipeline's (shards,
actors, rows, simulation, the driver's aggregation). The train split is written once more with its trajectories
in a seeded random order, each trajectory's annotations still together (results/bench/growth-data, the rest of the
prepared folder linked): the first N samples (`--max-samples`) are then a like mix of task types at every size
(the prepared order is by task type, short look-at plans first), and a scene is built once per about 15 rows at
every size (shuffling the annotations themselves would build one per 5 at 1k)."""
from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from benchmarks.common import ALFRED, ROOT, save  # noqa: E402
from roblm.planners.base import Planned, Planner  # noqa: E402

BENCH = ROOT / "results" / "bench"
DATA = Path(os.environ.get("ROBLM_DATA", BENCH / "data"))
GROWTH_DATA = BENCH / "growth-data"
WORK = BENCH / "growth"
PER_SAMPLE = 5
SIZES = {"1k": 200, "10k": 2000, "100k": None}   # samples (None: all 19,970), each with PER_SAMPLE rows
# A shared 2-core VM's speed drifts 10-15% within minutes (one process, the same work: 4.1-4.6 ms a row), as
# much as the change asked about: each size runs REPEAT times, the sizes interleaved, and its faster run counts
# (every run is in the file)
REPEAT = int(os.environ.get("GROWTH_REPEAT", "2"))


def variants(plan: str) -> list[str]:
    """The plan and four corruptions: last step dropped, first step dropped, no navigation, steps reversed."""
    steps = [re.sub(r"^\d+\.", "", s) for s in re.split(r" (?=\d+\.)", plan.strip())]
    forms = [steps, steps[:-1], steps[1:], [s for s in steps if not s.startswith("GotoLocation")], steps[::-1]]
    return [" ".join(f"{i}.{s}" for i, s in enumerate(f)) for f in forms]


class ReplayPlanner(Planner):
    """Five plans per sample from its ground truth (a planner actor's lookup): the growth benchmark's planner."""

    name = "growth-replay"

    def plan(self, rows: list[dict]) -> list[Planned]:
        return [Planned(texts=variants(r["plan"])) for r in rows]


def ensure_data() -> Path:
    """The prepared data with the train split's trajectories in a seeded random order (annotations together)."""
    import numpy as np
    import pandas as pd
    if not (DATA / "train.parquet").is_file():
        subprocess.run([sys.executable, "-m", "roblm.cli", "prepare", "--alfred", ALFRED, "--out", DATA,
                        "--no-progress"], check=True, cwd=ROOT)
    if not (GROWTH_DATA / "train.parquet").is_file():
        GROWTH_DATA.mkdir(parents=True, exist_ok=True)
        for p in DATA.iterdir():
            if p.name != "train.parquet" and not (GROWTH_DATA / p.name).exists():
                (GROWTH_DATA / p.name).symlink_to(p.resolve())
        df = pd.read_parquet(DATA / "train.parquet")
        trials = df.trial_id.drop_duplicates().to_numpy()
        rank = dict(zip(np.random.default_rng(0).permutation(trials), range(len(trials))))
        df = df.assign(_r=df.trial_id.map(rank)).sort_values(["_r", "annotation"], kind="stable").drop(columns="_r")
        df.to_parquet(GROWTH_DATA / "train.parquet", index=False)
    return GROWTH_DATA


def job(size: str, samples: int | None, data: Path, run_id: str) -> dict:
    env = {**os.environ, "PYTHONPATH": str(ROOT), "PATH": f"{Path(sys.executable).parent}:{os.environ['PATH']}"}
    cmd = [sys.executable, "jobs/eval.py", "--planner", "benchmarks.growth:ReplayPlanner", "--data", data,
           "--alfred", ALFRED, "--splits", "train", "--planner-actors", "1", "--simulator-actors", "2",
           "--ray-num-cpus", "3", "--out", WORK, "--run-id", run_id, "--no-progress"]
    cmd += ["--max-samples", str(samples)] if samples else []
    r = subprocess.run(cmd, cwd=ROOT, env=env, capture_output=True, text=True)
    if r.returncode != 0:
        raise SystemExit(f"{size}: {r.stderr[-3000:]}")
    out = json.loads(r.stdout)
    t, summary = out["timings"], json.loads((WORK / run_id / "summary.json").read_text())
    rows = summary["rows"]
    return {"samples": rows // PER_SAMPLE, "rows": rows, "errors": summary["errors"], "job_s": out["seconds"],
            "startup_s": round(t.get("ray_init_s", 0) + t["actors_s"], 2), "shards_s": t["shards_s"],
            "finish_s": t.get("finish_s"), "ms_per_row_shards": round(1000 * t["shards_s"] / rows, 3),
            "ms_per_row_job": round(1000 * out["seconds"] / rows, 3),
            "peak_rss_mb": t["peak_rss_mb"], "success": summary["by_split"]["train"]["success"]}


def plot(results: dict, path: Path) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    rows = [r["rows"] for r in results.values()]
    fig, (a, b) = plt.subplots(1, 2, figsize=(9, 3.4))
    a.plot(rows, [r["ms_per_row_shards"] for r in results.values()], "o-", label="shards")
    if all(r["ms_per_row_job"] for r in results.values()):
        a.plot(rows, [r["ms_per_row_job"] for r in results.values()], "s--", label="whole job")
    a.set(xscale="log", xlabel="rows", ylabel="ms per row", title="time per row", ylim=(0, None))
    a.legend()
    for kind, mark in (("driver", "o-"), ("planner", "^-"), ("simulator", "s-")):
        b.plot(rows, [r["peak_rss_mb"].get(kind) for r in results.values()], mark, label=kind)
    b.set(xscale="log", xlabel="rows", ylabel="MiB", title="peak resident memory", ylim=(0, None))
    b.legend()
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)


def main() -> None:
    data = ensure_data()
    shutil.rmtree(WORK, ignore_errors=True)
    runs: dict = {size: [] for size in SIZES}
    for r in range(REPEAT):
        for size, samples in SIZES.items():
            runs[size].append(job(size, samples, data, f"{size}-{r}"))
            print(size, r, runs[size][-1], flush=True)
            shutil.rmtree(WORK / f"{size}-{r}", ignore_errors=True)
    # time: the faster run; memory: the larger peak of any run
    results = {size: {**min(rs, key=lambda x: x["shards_s"]), "repeats": rs,
                      "peak_rss_mb": {k: max(x["peak_rss_mb"][k] for x in rs) for k in rs[0]["peak_rss_mb"]}}
               for size, rs in runs.items()}
    a, b = results["10k"], results["100k"]
    change = {"ms_per_row_shards": round(b["ms_per_row_shards"] / a["ms_per_row_shards"] - 1, 3),
              "driver_peak_rss": round(b["peak_rss_mb"]["driver"] / a["peak_rss_mb"]["driver"] - 1, 3)}
    if a["ms_per_row_job"] and b["ms_per_row_job"]:
        change["ms_per_row_job"] = round(b["ms_per_row_job"] / a["ms_per_row_job"] - 1, 3)
    plot(results, ROOT / "docs" / "img" / "growth.png")
    save("growth", {"planner": "benchmarks.growth:ReplayPlanner", "plans_per_sample": PER_SAMPLE, "repeat": REPEAT,
                    "actors": {"planner": 1, "simulator": 2}, "runs": results, "change_10k_to_100k": change})


if __name__ == "__main__":
    main()
