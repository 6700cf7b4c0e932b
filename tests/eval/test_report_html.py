"""`roblm report --html` opened in headless Chromium (Debian's chromium): no console errors, the filters and the
sample pages work; and `roblm compare` on an expert run and a worse one."""
from __future__ import annotations

import json
import os
import random
import shutil
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest

from roblm.eval.config import EvalConfig
from roblm.eval.execute import run_local
from roblm.sim.check_simulator import check
from tests.conftest import LAYOUTS, SAMPLE

ROOT = Path(__file__).resolve().parents[2]
CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")


@pytest.fixture(scope="module")
def runs(prepared_sample, builder, trajectories, tmp_path_factory):
    """Two runs of the sample's validation samples through --planner file: the expert's plans, and a worse
    planner (each sample's plan one of its corruptions, drawn with a fixed seed)."""
    tmp = tmp_path_factory.mktemp("runs")
    valid = [t for t in trajectories if t.split != "train"]
    plans: list = []
    check(valid, builder, "visible", plans_out=plans)
    df = pd.DataFrame(plans)
    expert = df[df.corruption == "unchanged"]
    rng = random.Random(0)
    worse = df.assign(draw=[rng.random() for _ in range(len(df))]).sort_values("draw") \
        .drop_duplicates(["split", "trial_id", "annotation"]).drop(columns="draw").assign(sample=0)
    out = {}
    for name, p in (("expert", expert), ("worse", worse)):
        f = tmp / f"{name}.jsonl"
        p.drop(columns=["corruption", "expected_class"]).to_json(f, orient="records", lines=True)
        cfg = EvalConfig(data=str(prepared_sample), alfred=str(SAMPLE), layouts=str(LAYOUTS), planner="file",
                         plans=str(f), shard_size=32)
        out[name] = Path(run_local(cfg, tmp, name).out)
    cfg = EvalConfig(data=str(prepared_sample), alfred=str(SAMPLE), layouts=str(LAYOUTS), planner="file",
                     plans=str(tmp / "expert.jsonl"), splits=("valid_seen",))
    out["seen_only"] = Path(run_local(cfg, tmp, "seen_only").out)
    return out


def worse_row(page, worse: pd.DataFrame) -> dict:
    """The row of the worse run whose page is open (its trial and annotation from the page's heading)."""
    words = page.locator("#sample h2").inner_text().split()
    trial, ann = words[0], int(words[words.index("annotation") + 1])
    return worse[(worse.trial_id == trial) & (worse.annotation == ann)].iloc[0].to_dict()


def _roblm(*args):
    return subprocess.run([sys.executable, "-m", "roblm.cli", *map(str, args)], capture_output=True, text=True,
                          cwd=ROOT)


def test_compare_shows_the_worse_run_below_the_expert(runs, tmp_path):
    r = _roblm("compare", runs["expert"], runs["worse"], "--out", tmp_path)
    assert r.returncode == 0, r.stderr
    c = json.loads((tmp_path / "compare.json").read_text())
    o = c["comparisons"][0]["overall"]
    assert c["samples"]["shared"] == 84 and o["n"] == 84
    d = o["success"]["difference"]
    assert d["value"] < -0.3 and d["ci95"][1] < 0 and d["ci95"][0] <= d["value"] <= d["ci95"][1]
    mc = o["success"]["mcnemar"]
    assert mc["only_b"] <= 1 and mc["only_a"] > 20 and mc["p"] < 1e-4
    assert o["exact_match"]["a"] == 1.0 and o["exact_match"]["difference"]["value"] < 0
    assert set(c["comparisons"][0]["by_split"]) == {"valid_seen", "valid_unseen"}
    assert "plans" in c["config_diff"] and "planner" not in c["config_diff"]
    md = (tmp_path / "compare.md").read_text()
    assert "## What differs" in md and "McNemar" in md and (tmp_path / "compare.png").stat().st_size > 10_000
    assert "success -0." in r.stdout


def test_compare_refuses_different_sample_sets_unless_intersect(runs, tmp_path):
    r = _roblm("compare", runs["expert"], runs["seen_only"], "--out", tmp_path)
    assert r.returncode == 2 and "different samples" in r.stderr and "42 are shared" in r.stderr, r.stderr
    assert not (tmp_path / "compare.json").exists()
    r = _roblm("compare", runs["expert"], runs["seen_only"], "--out", tmp_path, "--intersect")
    assert r.returncode == 0, r.stderr
    c = json.loads((tmp_path / "compare.json").read_text())
    assert c["samples"]["shared"] == 42 and list(c["samples"]["beyond_shared"].values()) == [42, 0]
    assert c["comparisons"][0]["overall"]["success"]["difference"]["value"] == 0.0
    assert c["config_diff"]["splits"]


def test_html_report_renders_and_filters_in_headless_chromium(runs, tmp_path):
    if CHROMIUM is None:   # CI (.ci/run) installs it and sets ROBLM_REQUIRE_CHROMIUM: there the test cannot skip
        assert not os.environ.get("ROBLM_REQUIRE_CHROMIUM"), "chromium is not installed"
        pytest.skip("Debian's chromium is not installed (apt-get install chromium; .ci/run installs it)")
    from playwright.sync_api import expect, sync_playwright
    r = _roblm("report", runs["expert"], runs["worse"], "--out", tmp_path, "--html")
    assert r.returncode == 0, r.stderr
    page_file = tmp_path / "report.html"
    assert page_file.stat().st_size < 3_000_000
    rows = pd.concat([pd.read_parquet(runs[k] / "samples") for k in ("expert", "worse")])
    errors = []
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=CHROMIUM, headless=True, args=[
            "--no-sandbox", "--disable-gpu", "--disable-background-networking", "--disable-component-update",
            "--disable-sync", "--no-first-run"])
        page = browser.new_page(viewport={"width": 1300, "height": 900})
        page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
        page.on("pageerror", lambda e: errors.append(str(e)))
        page.goto(page_file.as_uri())
        assert page.locator("#count").inner_text() == f"{len(rows)} of {len(rows)} samples"
        assert page.locator("table.tbl").count() >= 6 and page.locator(".plots img").count() == 2
        # filter: the worse run's unreachable plans of valid_unseen
        page.select_option("#f-run", "1")
        page.select_option("#f-split", "valid_unseen")
        page.select_option("#f-cls", "unreachable")
        worse = pd.read_parquet(runs["worse"] / "samples")
        want = worse[(worse.split == "valid_unseen") & (worse.failure_class == "unreachable")]
        listed = page.locator("#list tbody tr")
        assert listed.count() == len(want) > 0
        assert set(listed.evaluate_all("rs => rs.map(r => r.dataset.cls)")) == {"unreachable"}
        page.select_option("#f-cls", "")
        page.select_option("#f-type", "pick_and_place_simple")
        assert set(listed.evaluate_all("rs => rs.map(r => r.dataset.type)")) == {"pick_and_place_simple"}
        # a failed sample's page: goal, aligned steps with the failing one marked, a map with the path
        page.select_option("#f-type", "")
        page.select_option("#f-cls", "unreachable")
        listed.first.click()
        # the click changes the location's hash; the page renders on hashchange, after click() returns
        expect(page.locator("#sample")).to_be_visible()
        expect(page.locator("#index")).to_be_hidden()
        assert page.locator("#sample h2 .cls-unreachable").count() == 1
        assert page.locator("#steps tr.step-bad").count() >= 1
        assert page.locator("#map rect.cell").count() > 50 and page.locator("#map rect.rec").count() > 3
        points = page.locator("#path").get_attribute("points")
        # the path the navigation walked: grid cells, one axis at a time, not straight lines between the stops
        pts = [tuple(map(float, p.split(","))) for p in points.split()]
        walks = sum(st["path"] is not None and len(st["path"]) > 0 for st in worse_row(page, worse)["sim_steps"])
        assert len(pts) > walks + 1
        aligned = sum(abs(a[0] - b[0]) < 1e-6 or abs(a[1] - b[1]) < 1e-6 for a, b in zip(pts, pts[1:]))
        assert aligned >= 0.8 * (len(pts) - 1)
        # the answer as it came, beside the plan it was read as
        shown = worse_row(page, worse)
        assert page.locator("#answer pre.raw").inner_text() == shown["completion"].strip()
        assert page.locator("#answer li").count() == len(shown["parsed_plan"].split())
        page.fill("#step", "0")
        page.locator("#step").dispatch_event("input")
        assert page.locator("#step-label").inner_text() == "start"
        assert page.locator("#path").get_attribute("points").count(",") == 1 < points.count(",")
        page.go_back()
        expect(page.locator("#index")).to_be_visible()
        assert page.locator("#list tbody tr").count() == len(want)
        browser.close()
    assert errors == []


def test_a_step_run_pairs_with_plan_mode_and_its_page_shows_the_episode_turn_by_turn(runs, prepared_sample,
                                                                                       tmp_path):
    """`roblm compare` pairs a plan-mode run with a step-mode run of the same samples (the expert: no
    difference); the HTML page of an episode lists its turns (action, outcome, observation) beside the map."""
    step = Path(run_local(EvalConfig(data=str(prepared_sample), alfred=str(SAMPLE), layouts=str(LAYOUTS),
                                     planner="expert", loop="step", dialect="alfworld", shard_size=32),
                          tmp_path, "step").out)
    r = _roblm("compare", runs["expert"], step, "--out", tmp_path / "cmp")
    assert r.returncode == 0, r.stderr
    o = json.loads((tmp_path / "cmp" / "compare.json").read_text())["comparisons"][0]["overall"]
    assert o["n"] == 84 and o["success"]["a"] == o["success"]["b"] == 1.0
    assert o["success"]["mcnemar"]["only_a"] == o["success"]["mcnemar"]["only_b"] == 0
    if CHROMIUM is None:
        assert not os.environ.get("ROBLM_REQUIRE_CHROMIUM"), "chromium is not installed"
        pytest.skip("Debian's chromium is not installed (apt-get install chromium; .ci/run installs it)")
    from playwright.sync_api import expect, sync_playwright
    r = _roblm("report", step, "--out", tmp_path / "rep", "--html")
    assert r.returncode == 0, r.stderr
    rows = pd.read_parquet(step / "samples").sort_values(["split", "trial_id", "annotation"])
    errors = []
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=CHROMIUM, headless=True, args=["--no-sandbox", "--disable-gpu"])
        page = browser.new_page(viewport={"width": 1300, "height": 900})
        page.on("pageerror", lambda e: errors.append(str(e)))
        page.goto((tmp_path / "rep" / "report.html").as_uri())
        page.locator("#list tbody tr").first.click()
        expect(page.locator("#sample")).to_be_visible()
        words = page.locator("#sample h2").inner_text().split()
        row = rows[(rows.trial_id == words[0]) & (rows.annotation == int(words[words.index("annotation") + 1]))]
        trace = row.iloc[0]["trace"]
        assert page.locator("#sample h3", has_text="turn by turn").count() == 1
        assert page.locator("#steps tbody tr").count() == len(trace) > 2
        assert page.locator("#steps pre.obs").first.inner_text() == trace[0]["observation"]
        assert page.locator("#steps code").first.inner_text() == trace[0]["action"]
        assert len(page.locator("#path").get_attribute("points").split()) >= 2
        browser.close()
    assert not errors, errors


PAYLOADS = ("<!--<script>", "</script><script>window.pwned=1</script>", "<img src=x onerror=\"window.pwned=2\">",
            "javascript:window.pwned=3", "\u2028\u2029&amp;<b>")


def test_no_string_in_a_row_changes_how_the_page_parses(runs, prepared_sample, tmp_path):
    """Answers holding HTML's script-data traps (`<!--<script>` leaves a naively embedded JSON block open to the
    page's end), tags, handlers and line separators: every sample still listed, each payload shown as text, no
    script of theirs run, no console error."""
    if CHROMIUM is None:
        assert not os.environ.get("ROBLM_REQUIRE_CHROMIUM"), "chromium is not installed"
        pytest.skip("Debian's chromium is not installed (apt-get install chromium; .ci/run installs it)")
    from playwright.sync_api import expect, sync_playwright
    plans = pd.read_json(runs["expert"].parent / "expert.jsonl", lines=True)
    plans = plans[plans.split == "valid_seen"].reset_index(drop=True)
    plans.loc[:len(PAYLOADS) - 1, "plan"] = [p + " " + plan for p, plan in zip(PAYLOADS, plans.plan)]
    f = tmp_path / "hostile.jsonl"
    plans.to_json(f, orient="records", lines=True)
    cfg = EvalConfig(data=str(prepared_sample), alfred=str(SAMPLE), layouts=str(LAYOUTS), planner="file",
                     plans=str(f), splits=("valid_seen",))
    run = Path(run_local(cfg, tmp_path, "hostile").out)
    r = _roblm("report", run, "--out", tmp_path / "page", "--html")
    assert r.returncode == 0, r.stderr
    n = len(pd.read_parquet(run / "samples"))
    errors = []
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=CHROMIUM, headless=True, args=["--no-sandbox", "--disable-gpu"])
        page = browser.new_page()
        page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
        page.on("pageerror", lambda e: errors.append(str(e)))
        page.on("dialog", lambda d: (errors.append(f"dialog {d.message}"), d.dismiss()))
        page.goto((tmp_path / "page" / "report.html").as_uri())
        assert page.locator("#count").inner_text() == f"{n} of {n} samples"
        # the data block as the browser parsed it: every answer whole, the payloads in it as text
        shown = page.evaluate("JSON.parse(document.getElementById('data').textContent).samples.map(s => s.answer)")
        page.locator("#list tbody tr").first.click()
        expect(page.locator("#sample")).to_be_visible()
        assert page.locator("#answer pre.raw").inner_text() != ""
        assert page.evaluate("window.pwned") is None
        browser.close()
    assert errors == [] and len(shown) == n
    for payload in PAYLOADS:
        assert any(payload in (s or "") for s in shown), payload
