"""Scaling on a large run: the train split's 19,970 annotations as an evaluation set (offline no-context tiny model,
greedy, with simulation) through `jobs/eval.py` against a Ray head already running, with 1 worker (one generation
and one simulator actor on one core) and 2 workers (two of each on two cores). Reported per run: the job's wall
time, start-up (ray.init connecting, then every actor created and ready, the shards cut meanwhile) apart from the
shards' time, and whether both runs wrote the same rows.

Usage: ROBLM_DATA=<roblm prepare folder> ROBLM_CHECKPOINT=<tiny no-context checkpoint> python benchmarks/scale_bench.py
(SCALE_SPLITS, default train; SCALE_MAX_SAMPLES, default all)
"""
from __future__ import annotations

import os
import shutil
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from benchmarks.common import save  # noqa: E402
from benchmarks.eval_bench import CKPT, ROBLM, WORKERS, on_cluster, rows  # noqa: E402


def main() -> None:
    splits = os.environ.get("SCALE_SPLITS", "train")
    extra = ["--splits", splits]
    if os.environ.get("SCALE_MAX_SAMPLES"):
        extra += ["--max-samples", os.environ["SCALE_MAX_SAMPLES"]]
    out = Path(tempfile.mkdtemp(prefix="scale-bench-"))
    runs = {}
    for n, (cores, workers) in WORKERS.items():
        r = on_cluster(out, f"workers{n}", cores, 2 * n, ROBLM + workers + extra)
        r["startup_s"] = round(r["ray_init_s"] + r["actors_s"], 2)
        runs[f"workers_{n}"] = r
    one, two = runs["workers_1"], runs["workers_2"]
    save("scale", {
        "splits": splits.split(","), "annotations": one["rows"], "checkpoint": CKPT, "context": "none",
        "decoding": "greedy", "simulate": True, "runs": runs,
        "speedup_1_to_2": {"wall": round(one["wall_s"] / two["wall_s"], 2),
                           "shards": round(one["shards_s"] / two["shards_s"], 2)},
        "identical_rows": bool(rows(out, "workers1").equals(rows(out, "workers2"))),
        "note": "against a running head (its start not counted); wall_s: job process start to exit (interpreter, "
                "imports, summary included); startup_s = ray_init_s (connect) + actors_s (actors created until all "
                "are ready; the shards are cut meanwhile, cut_s); shards_s: all shards written.",
    })
    shutil.rmtree(out, ignore_errors=True)


if __name__ == "__main__":
    main()
