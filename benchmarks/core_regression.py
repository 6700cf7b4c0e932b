"""The evaluation core against the code before it: the same samples through the old commands (a git worktree at
OLD) and the new core, compared column by column for every column the old rows had.

Usage: python benchmarks/core_regression.py OLD_COMMIT [--alfred ../shared/alfred] [--work /tmp/roblm-regression]
Writes benchmarks/results/core_regression.{json,md}.
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
from pathlib import Path

import pandas as pd

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
VOLATILE = {"seconds", "gen_seconds", "sim_seconds", "shard_seconds", "run_id", "config_hash", "traceback", "git_commit"}


def sh(args, tree: Path, **kw):
    env = {**os.environ, "PYTHONPATH": str(tree)}
    r = subprocess.run(args, cwd=tree, env=env, capture_output=True, text=True, **kw)
    if r.returncode not in (0, 1):
        raise SystemExit(f"{' '.join(map(str, args))} failed in {tree}:\n{r.stderr[-3000:]}")
    return r


def roblm(tree: Path, *args):
    return sh([sys.executable, "-c", "import sys; from roblm.cli import main; sys.exit(main(sys.argv[1:]))", *args], tree)


def splits_of(folder: Path, splits) -> pd.DataFrame:
    return pd.concat([pd.read_parquet(folder / f"{s}.parquet") for s in splits], ignore_index=True)


def norm(v):
    """A value as comparable text: arrays and lists element by element, floats rounded."""
    if hasattr(v, "tolist"):
        v = v.tolist()
    if v is None or (isinstance(v, float) and v != v):
        return "null"   # pandas reads a null string as NaN or None, depending on the column's Arrow type
    if isinstance(v, float):
        return f"{v:.6g}"
    if isinstance(v, (list, tuple)):
        return "[" + ",".join(norm(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ",".join(f"{k}:{norm(x)}" for k, x in sorted(v.items())) + "}"
    return str(v)


def compare(name: str, old: pd.DataFrame, new: pd.DataFrame, key: list[str], renames: dict[str, str]) -> dict:
    """Every old column (renamed where the core names it differently) against the new rows, matched on `key`."""
    old = old.rename(columns=renames)
    cols = [c for c in old.columns if c not in VOLATILE and c not in key]
    missing = [c for c in cols if c not in new.columns]
    merged = old.merge(new, on=key, how="outer", suffixes=("_old", "_new"), indicator=True)
    unmatched = int((merged["_merge"] != "both").sum())
    diffs = {}
    for c in cols:
        if c in missing:
            continue
        a, b = merged[f"{c}_old"].map(norm), merged[f"{c}_new"].map(norm)
        bad = merged[a != b]
        if len(bad):
            diffs[c] = {"rows": len(bad), "example": {k: norm(bad.iloc[0][k]) for k in key} |
                        {"old": norm(bad.iloc[0][f"{c}_old"]), "new": norm(bad.iloc[0][f"{c}_new"])}}
    return {"comparison": name, "rows_old": len(old), "rows_new": len(new), "unmatched": unmatched,
            "columns_compared": len(cols) - len(missing), "columns_missing_in_new": missing,
            "renamed": renames, "differing_columns": diffs}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("old", help="commit of the code before the core")
    ap.add_argument("--alfred", default=str((ROOT.parent / "shared" / "alfred").resolve()))
    ap.add_argument("--work", default="/tmp/roblm-regression")
    a = ap.parse_args()
    work = Path(a.work)
    sample, layouts = Path(a.alfred) / "sample", Path(a.alfred) / "layouts"
    old_tree = work / "old"
    if not old_tree.exists():
        subprocess.run(["git", "worktree", "add", "-f", str(old_tree), a.old], cwd=ROOT, check=True)
    data, ck = work / "data", work / "ckpt"
    if not (data / "valid_seen.parquet").is_file():
        roblm(ROOT, "prepare", "--alfred", str(sample), "--layouts", str(layouts), "--out", str(data), "--no-progress")
    if not (ck / "model.safetensors").is_file():
        roblm(ROOT, "train", "--data", str(data), "--out", str(ck), "--model-config", "tiny", "--vocab-size", "500",
              "--epochs", "3", "--lr", "3e-3", "--batch-size", "8", "--threads", "2", "--no-progress")
    loc = ["--alfred", str(sample), "--layouts", str(layouts)]
    all_splits = ("train", "valid_seen", "valid_unseen")
    valid = ("valid_seen", "valid_unseen")
    results = []
    import shutil
    for d in ("sim", "fd", "eval", "job"):   # every run afresh; the prepared data and checkpoint are kept
        for side in ("old", "new"):
            shutil.rmtree(work / f"{side}_{d}", ignore_errors=True)

    # 1. the expert's plans from words, every trajectory of the sample
    roblm(old_tree, "simulate", *loc, "--out", str(work / "old_sim"), "--no-progress")
    roblm(ROOT, "simulate", *loc, "--out", str(work / "new_sim"), "--no-progress")
    from roblm.eval.summary import read_samples
    results.append(compare("roblm simulate (expert, words)", splits_of(work / "old_sim", all_splits),
                           read_samples(work / "new_sim"), ["split", "trial_id"],
                           {"plan": "generated", "steps": "sim_steps"}))

    # 2. Fast Downward on the validation splits, every plan validated
    roblm(old_tree, "baseline", *loc, "--workers", "2", "--out", str(work / "old_fd"), "--no-progress")
    roblm(ROOT, "baseline", *loc, "--workers", "2", "--out", str(work / "new_fd"), "--no-progress")
    new_fd = read_samples(work / "new_fd")
    new_fd["agree"] = [None if v is None or v != v else bool(v) == bool(s)
                       for v, s in zip(new_fd.validator_valid, new_fd.success)]
    results.append(compare("roblm baseline (fd)", splits_of(work / "old_fd", valid), new_fd, ["split", "trial_id"],
                           {"status": "fd_status", "message": "fd_message", "plan": "generated"}))

    # 3. a tiny RobLM model: `roblm evaluate --simulate` and the job's per-shard rows
    roblm(old_tree, "evaluate", "--checkpoint", str(ck), "--data", str(data), "--simulate", *loc,
          "--out", str(work / "old_eval"), "--no-progress")
    roblm(ROOT, "evaluate", "--checkpoint", str(ck), "--data", str(data), "--simulate", *loc,
          "--out", str(work / "new_eval"), "--no-progress")
    key = ["split", "trial_id", "annotation", "sample"]
    results.append(compare("roblm evaluate --simulate (tiny RobLM)", splits_of(work / "old_eval", valid),
                           read_samples(work / "new_eval"), key, {}))
    job = [sys.executable, "jobs/eval.py", "--local", "--planner", "roblm", "--checkpoint", str(ck), "--data", str(data),
           *loc, "--run-id", "job"]
    sh(job + ["--out", str(work / "old_job")], old_tree)
    sh(job + ["--out", str(work / "new_job")], ROOT)
    results.append(compare("jobs/eval.py --local (tiny RobLM)", read_samples(work / "old_job" / "job"),
                           read_samples(work / "new_job" / "job"), key, {}))

    out = ROOT / "benchmarks" / "results"
    out.mkdir(parents=True, exist_ok=True)
    (out / "core_regression.json").write_text(json.dumps({"old": a.old, "results": results}, indent=2))
    lines = [f"Old code: {a.old}; new: the working tree. Rows matched on their key; every old column compared "
             "(volatile ones, timings, run ids and hashes, left out).", "",
             "| comparison | rows old / new | unmatched | columns compared | missing in new | differing |", "|---" * 6 + "|"]
    for r in results:
        diff = ", ".join(f"{c} ({d['rows']})" for c, d in r["differing_columns"].items()) or "none"
        lines.append(f"| {r['comparison']} | {r['rows_old']} / {r['rows_new']} | {r['unmatched']} | "
                     f"{r['columns_compared']} | {', '.join(r['columns_missing_in_new']) or 'none'} | {diff} |")
    (out / "core_regression.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    return 0 if all(not r["differing_columns"] and not r["unmatched"] and not r["columns_missing_in_new"]
                    for r in results) else 1


if __name__ == "__main__":
    sys.exit(main())
