"""Failure classes, `roblm compare` and `roblm report --html` on both validation splits, through the public commands:

1. `roblm check-simulator --plans-out`: every corrupted expert plan (both reaches' classes come from one rule);
2. `jobs/eval.py --local --planner file` on all of them: the rows' failure_class per corruption (the table of
   docs/analysis.md), and on two 1641-sample plans files: the expert's plans, and a worse planner (each sample's
   plan one of its corruptions, drawn with seed 0);
3. `roblm compare` of the two; `roblm report --html` of the worse run, opened in headless Chromium, with the
   screenshots docs/img/report_index.png and docs/img/report_sample.png.

    ROBLM_DATA=<roblm prepare out> python benchmarks/analysis_bench.py

Runs go to results/bench/analysis/ (kept, so the figures can be made again); figures to
benchmarks/results/analysis.json."""
from __future__ import annotations

import json
import os
import random
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from benchmarks.common import ALFRED, ROOT, save  # noqa: E402

WORK = ROOT / "results" / "bench" / "analysis"
REACH = os.environ.get("REACH", "visible")


def sh(*args) -> subprocess.CompletedProcess:
    r = subprocess.run([str(a) for a in args], cwd=ROOT, capture_output=True, text=True)
    if r.returncode not in (0, 1):   # check-simulator exits 1 where a bound is exceeded: the figures still count
        raise SystemExit(f"{' '.join(map(str, args))}: exit {r.returncode}\n{r.stderr[-3000:]}")
    return r


def evaluate(data: str, plans: Path, run_id: str) -> Path:
    sh(sys.executable, "jobs/eval.py", "--local", "--planner", "file", "--plans", plans, "--data", data,
       "--alfred", ALFRED, "--reach", REACH, "--out", WORK, "--run-id", run_id, "--resume", "--no-progress")
    return WORK / run_id


def screenshots(html: Path) -> dict:
    from playwright.sync_api import sync_playwright
    chromium = shutil.which("chromium")
    img = ROOT / "docs" / "img"
    img.mkdir(parents=True, exist_ok=True)
    errors: list[str] = []
    with sync_playwright() as p:
        b = p.chromium.launch(executable_path=chromium, args=["--no-sandbox", "--disable-gpu",
                                                              "--disable-background-networking", "--no-first-run"])
        page = b.new_page(viewport={"width": 1280, "height": 1000})
        page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
        page.on("pageerror", lambda e: errors.append(str(e)))
        t0 = time.perf_counter()
        page.goto(html.as_uri())
        page.wait_for_selector("#list tbody tr")
        load_s = time.perf_counter() - t0
        page.screenshot(path=str(img / "report_index.png"))
        page.select_option("#f-cls", "precondition")
        page.select_option("#f-split", "valid_unseen")
        listed = page.locator("#list tbody tr").count()
        page.locator("#list tbody tr").first.click()
        page.wait_for_selector("#map")
        page.screenshot(path=str(img / "report_sample.png"), full_page=True)
        b.close()
    return {"console_errors": errors, "load_seconds": round(load_s, 2), "precondition_valid_unseen_listed": listed}


def main() -> None:
    data = os.environ.get("ROBLM_DATA")
    if not data:
        raise SystemExit("set ROBLM_DATA to a `roblm prepare` output folder (both validation splits)")
    WORK.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    corrupted = WORK / f"corrupted_{REACH}.jsonl"
    sh(sys.executable, "-m", "roblm.cli", "check-simulator", "--alfred", ALFRED, "--data", data, "--reach", REACH,
       "--no-progress", "--summary-json", WORK / f"check_{REACH}.json", "--plans-out", corrupted)
    check = json.loads((WORK / f"check_{REACH}.json").read_text())
    plans = pd.read_json(corrupted, lines=True, dtype={"trial_id": str})
    t_check = time.perf_counter() - t0

    # every corrupted plan through --planner file: the class per row, against the class check-simulator gave
    all_run = evaluate(data, corrupted, f"corrupted-{REACH}")
    rows = pd.read_parquet(all_run / "samples")
    m = rows.merge(plans, on=["split", "trial_id", "annotation", "sample"], validate="one_to_one")
    table = m.groupby("corruption").failure_class.value_counts(normalize=True).unstack(fill_value=0.0).round(4)
    t_all = time.perf_counter() - t0 - t_check

    expert = plans[plans.corruption == "unchanged"].assign(sample=0)
    rng = random.Random(0)
    worse = plans.assign(draw=[rng.random() for _ in range(len(plans))]).sort_values("draw") \
        .drop_duplicates(["split", "trial_id", "annotation"]).drop(columns="draw").assign(sample=0)
    runs = {}
    for name, p in (("expert", expert), ("worse", worse)):
        f = WORK / f"{name}_{REACH}.jsonl"
        p.drop(columns=["corruption", "expected_class"]).to_json(f, orient="records", lines=True)
        runs[name] = evaluate(data, f, f"{name}-{REACH}")
    cmp_dir = WORK / f"compare-{REACH}"
    sh(sys.executable, "-m", "roblm.cli", "compare", runs["expert"], runs["worse"], "--out", cmp_dir)
    comp = json.loads((cmp_dir / "compare.json").read_text())["comparisons"][0]["overall"]
    rep_dir = WORK / f"report-{REACH}"
    t1 = time.perf_counter()
    sh(sys.executable, "-m", "roblm.cli", "report", runs["worse"], "--out", rep_dir, "--html")
    report_s = time.perf_counter() - t1
    html = rep_dir / "report.html"
    shots = screenshots(html) if shutil.which("chromium") else {"skipped": "no chromium"}
    save(f"analysis_{REACH}", {
        "reach": REACH, "data": data, "corrupted_rows": len(rows), "plans_file_rows": len(plans),
        "class_matches_check_simulator": float((m.failure_class == m.expected_class).mean()),
        "failure_class_by_corruption": table.to_dict(orient="index"),
        "check_simulator": {"class_targets": check["class_targets"], "goal_at_start": check["goal_at_start"],
                            "trajectories": check["trajectories"]},
        "compare_expert_vs_worse": comp, "html_bytes": html.stat().st_size, "html_rows": len(worse),
        "report_seconds": round(report_s, 1), "browser": shots,
        "seconds": {"check_simulator": round(t_check, 1), "evaluate_corrupted": round(t_all, 1),
                    "total": round(time.perf_counter() - t0, 1)}})


if __name__ == "__main__":
    main()
