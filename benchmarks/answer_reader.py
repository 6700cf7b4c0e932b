"""The answer reader on the hand-written suite of model answers (benchmarks/answer_suite.py): how many read as
exactly the plan they mean, per style, and how many reach the goal in the simulator where the expert does, for the
reader of a past commit (--before, default the last one before issue 34) and the working tree's, in one run.

    python benchmarks/answer_reader.py [--before REV] [--data DIR]

Writes benchmarks/results/answer_reader.json."""
from __future__ import annotations

import argparse
import importlib.util
import subprocess
import sys
import tempfile
from collections import Counter
from pathlib import Path

import pandas as pd

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from benchmarks.common import ALFRED, ROOT, save  # noqa: E402
from roblm.dataset.plan import parse_plan  # noqa: E402
from roblm.dataset.samples import splits_domain  # noqa: E402
from roblm.eval.config import EvalConfig  # noqa: E402
from roblm.eval.execute import run_local  # noqa: E402
from benchmarks.answer_suite import SUITE  # noqa: E402

SPLITS = ("valid_seen", "valid_unseen")


def reader_at(rev: str):
    """The answers module of a past commit, imported from its text (it imports only what is still there)."""
    src = subprocess.run(["git", "show", f"{rev}:roblm/planners/llm/answers.py"], cwd=ROOT, capture_output=True,
                         text=True, check=True).stdout
    path = Path(tempfile.mkdtemp()) / "answers_before.py"
    path.write_text(src)
    spec = importlib.util.spec_from_file_location("answers_before", path)
    mod = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = mod          # its dataclasses look their module up
    spec.loader.exec_module(mod)
    return mod


def simulate(data: Path, plans: list[dict], out: Path) -> pd.DataFrame:
    """Plans in the grammar scored and simulated through `--planner file`, a round per repeated sample key."""
    out.mkdir(parents=True, exist_ok=True)
    seen, rounds = Counter(), {}
    for p in plans:
        k = (p["split"], p["trial_id"], p["annotation"])
        rounds.setdefault(seen[k], []).append(p)
        seen[k] += 1
    got = []
    for r, ps in rounds.items():
        f = out / f"plans-{r}.jsonl"
        pd.DataFrame(ps).drop(columns=["i"]).to_json(f, orient="records", lines=True)
        cfg = EvalConfig(data=str(data), alfred=str(ALFRED / "sample"), layouts=str(ALFRED / "layouts"),
                         planner="file", plans=str(f), splits=SPLITS, shard_size=16)
        df = pd.read_parquet(Path(run_local(cfg, out, f"round{r}").out) / "samples")
        df = df[df.error.isna()]
        key = {(p["split"], p["trial_id"], p["annotation"]): p["i"] for p in ps}
        df["i"] = [key[(s, t, int(a))] for s, t, a in zip(df.split, df.trial_id, df.annotation)]
        got.append(df[["i", "success", "full_acc"]])
    return pd.concat(got).set_index("i").sort_index()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--before", default="a22bae6", help="the commit whose reader is the baseline")
    ap.add_argument("--data", default="", help="prepared sample (default: roblm prepare of the sample, here)")
    a = ap.parse_args()
    work = Path(tempfile.mkdtemp(prefix="answer_reader-"))
    data = Path(a.data) if a.data else work / "data"
    if not a.data:
        from roblm.dataset.prepare import PrepareOptions, prepare
        prepare(PrepareOptions(str(ALFRED / "sample"), str(ALFRED / "layouts"), str(data), progress=False))
    rows = pd.concat([pd.read_parquet(data / f"{s}.parquet") for s in SPLITS])
    domain = splits_domain(str(data), ("train", *SPLITS))
    import roblm.planners.answers as now
    readers = {"before": reader_at(a.before), "now": now}
    result = {"answers": len(SUITE), "styles": len({s for s, *_ in SUITE}), "before": a.before}
    expert = simulate(data, [{"i": i, "split": r.split, "trial_id": r.trial_id, "annotation": int(r.annotation),
                              "plan": r.plan} for i, r in enumerate(rows.itertuples())], work / "expert")
    result["expert_success"] = float(expert.success.mean())
    for name, mod in readers.items():
        per, plans = {}, []
        for i, (style, trial, ann, text) in enumerate(SUITE):
            r = rows[rows.trial_id.str.endswith(trial) & (rows.annotation == ann)].iloc[0]
            m = mod.map_answer(text, mod.Vocabulary.for_row(domain, r.to_dict()))
            per.setdefault(style, []).append(parse_plan(m.text).plan.text() == r.plan)   # the plan scored
            # the grammar as read; an answer not read at all as a plan that does not parse
            plans.append({"i": i, "split": r.split, "trial_id": r.trial_id, "annotation": int(ann),
                          "plan": m.text if m.form != "unmapped" else "0.Unreadable("})
        sim = simulate(data, plans, work / name)
        result[name] = {"exact": round(sum(map(sum, per.values())) / len(SUITE), 4),
                        "success": round(float(sim.success.mean()), 4),
                        "per_style": {s: f"{sum(v)}/{len(v)}" for s, v in per.items()}}
    save("answer_reader", result)


if __name__ == "__main__":
    main()
