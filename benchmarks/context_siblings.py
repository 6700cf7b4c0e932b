"""Does `scene_graph_in` learn from its sibling trials? Where objects lie is inferred from the floor plan's other
trajectories, and a trial of the same task may share this one's scene: this writes a copy of a prepared folder whose
SPLIT contexts use no evidence from trials of the same task, to evaluate a `scene_graph_in` model on both.

Usage: ROBLM_DATA=<prepare out> OUT=<new folder> [SPLIT=valid_unseen] python benchmarks/context_siblings.py, then
`roblm evaluate --data <each folder> ...` → benchmarks/results/context_siblings.json (rows whose context changed)."""
from __future__ import annotations

import gzip
import json
import os
import sys
from pathlib import Path

import pandas as pd

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from benchmarks.common import ALFRED, save  # noqa: E402
from roblm.dataset.graph2nl import graph2nl  # noqa: E402
from roblm.dataset.samples import TRAJECTORIES, World  # noqa: E402

DATA, OUT, SPLIT = Path(os.environ["ROBLM_DATA"]), Path(os.environ["OUT"]), os.environ.get("SPLIT", "valid_unseen")


def main() -> None:
    w = World(str(ALFRED), str(ALFRED / "layouts"), str(DATA), (SPLIT,))
    b = w.builder
    task_of = {}
    for f in (DATA / TRAJECTORIES).glob("*.jsonl.gz"):
        with gzip.open(f, "rt", encoding="utf-8") as fh:
            for line in fh:
                d = json.loads(line)
                task_of[d["trial_id"]] = d["task"]
    texts, dropped = {}, 0
    for (_, tid), t in w.trajectories.items():
        every = b.evidence.get(t.floor_plan, [])
        b.evidence[t.floor_plan] = [e for e in every if task_of.get(e.trial_id) != t.task]
        dropped += len(every) - len(b.evidence[t.floor_plan])
        lies_in = b.build(t, own=False).containment
        b.evidence[t.floor_plan] = every
        scene = b.build(t)
        texts[tid] = {sym: graph2nl(scene, "scene_graph_in", t.pddl_params, symbols=sym, types=b.types,
                                    lies_in=lies_in) for sym in (False, True)}
    OUT.mkdir(parents=True, exist_ok=True)
    for f in DATA.iterdir():   # the other files as they are
        if f.name != f"{SPLIT}.parquet" and not (OUT / f.name).exists():
            (OUT / f.name).symlink_to(f.resolve())
    df = pd.read_parquet(DATA / f"{SPLIT}.parquet")
    new = df.trial_id.map(lambda x: texts[x][True])
    changed = float((new != df.context_scene_graph_in_symbols).mean())
    df["context_scene_graph_in_symbols"], df["context_scene_graph_in_words"] = new, df.trial_id.map(lambda x: texts[x][False])
    df.to_parquet(OUT / f"{SPLIT}.parquet")
    save("context_siblings", {"data": str(DATA), "out": str(OUT), "split": SPLIT, "sibling_evidence_dropped": dropped,
                              "rows": len(df), "rows_whose_context_changed": round(changed, 4)})


if __name__ == "__main__":
    main()
