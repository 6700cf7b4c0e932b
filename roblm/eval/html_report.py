"""`roblm report --html`: one static page (opens from disk, no server) with the tables, the plots and every sample."""
from __future__ import annotations

import base64
import html
import json
import os
from pathlib import Path

import pandas as pd

from roblm import storage
from roblm.alfred.scene import GRID, load_layout
from roblm.alfred.trajectories import parse_object_id
from roblm.eval.runs import read_config
from roblm.sim.failures import DESCRIPTIONS, FAILURE_CLASSES, alignment
from roblm.dataset.plan import Plan, parse_plan

ASSETS = Path(__file__).with_name("html_assets")
NEWER = ("failure_class", "extra_steps", "missing_steps", "start_pose", "sim_steps", "trace")


# characters that could end or change the page's <script> block (`</script>`, `<!--<script>`: HTML's script data
# states), or a JavaScript string's line (U+2028, U+2029): as JSON escapes, which decode to the same text
_UNSAFE = {ord("<"): "\\u003c", ord(">"): "\\u003e", ord("&"): "\\u0026", 0x2028: "\\u2028", 0x2029: "\\u2029"}


def embedded_json(data) -> str:
    """Data as JSON that no string in it can break out of, inside a page's <script> element."""
    return json.dumps(data, separators=(",", ":"), default=str, allow_nan=False).translate(_UNSAFE)


def _plan(text) -> Plan:
    return parse_plan(text).plan if isinstance(text, str) else Plan(())


def _contexts(data: str | None, kind: str | None, symbols: bool) -> dict[tuple, str]:
    """(split, trial_id, annotation) -> the context text the planner read (the scene's objects where it read
    none), from the prepared data the run used; empty where that folder is gone."""
    if not data or not os.path.isdir(data):
        return {}
    col = f"context_{kind}_{'symbols' if symbols else 'words'}" if kind and kind != "none" else \
        "context_scene_knowledge_words"
    out = {}
    for f in sorted(Path(data).glob("*.parquet")):
        try:
            df = pd.read_parquet(f, columns=["split", "trial_id", "annotation", col])
        except Exception:   # an older or foreign file without that column: no context shown
            continue
        out |= {(r.split, r.trial_id, int(r.annotation)): getattr(r, col) for r in df.itertuples()}
    return out


def _floor_plan(layouts: str, fp: str) -> dict | None:
    """The reachable grid cells and the receptacles (type, x, z) of a floor plan, for the map."""
    try:
        lay = load_layout(layouts, fp)
    except Exception:   # layouts missing: the sample pages show no map, and say so
        return None
    recs = []
    for rid in lay.receptacle_poses:
        t, (x, _, z) = parse_object_id(rid)
        recs.append([t, round(x, 2), round(z, 2)])
    return {"grid": sorted([list(c) for c in lay.grid]), "cell": GRID, "receptacles": sorted(recs)}


def _sample(i: int, run: int, r, context: str | None) -> dict:
    """One row as the page needs it: identity, class, texts, the aligned plans and each step's outcome."""
    pred_plan, truth_plan = _plan(r.parsed_plan), _plan(r.target_plan)   # each parsed once
    pred, truth = [str(x) for x in pred_plan.steps], [str(x) for x in truth_plan.steps]
    steps = []
    for s in (r.sim_steps if r.sim_steps is not None else []):
        pose = list(s["pose"]) if s.get("pose") is not None and len(s["pose"]) else None
        walk = s.get("path")
        walk = [round(float(v), 3) for v in walk] if walk is not None and len(walk) else None
        steps.append([int(bool(s["ok"])), s["reason"] or "", s["instance"] or "", pose, walk])
    turns = []
    for t in (r.trace if r.trace is not None else []):   # --loop step: the episode turn by turn, on the map too
        pose = list(t["pose"]) if t.get("pose") is not None and len(t["pose"]) else None
        turns.append([t["action"] or "", t["thought"] or "", t["read"] or "", int(bool(t["ok"])), t["reason"] or "",
                      t["observation"] or ""])
        steps.append([int(bool(t["ok"])), t["reason"] or "", "", pose, None])
    if turns:
        pred = [t[2] or t[0] for t in turns]
    aligned = alignment(pred_plan, truth_plan)
    touched = {}
    for s in steps:
        oid = s[2].partition("#")[0]
        if oid and "|" in oid and not oid.startswith("loc|"):
            try:
                t, (x, _, z) = parse_object_id(oid)
            except (ValueError, IndexError):
                continue
            touched[oid] = [t, round(x, 2), round(z, 2)]
    ok = lambda v: None if v is None or pd.isna(v) else bool(v)   # noqa: E731
    text = lambda v: v if isinstance(v, str) else None   # noqa: E731  (a missing value is NaN, not JSON)
    return {"i": i, "run": run, "split": r.split, "trial": r.trial_id, "ann": int(r.annotation), "k": int(r.sample),
            "type": text(r.task_type) or "(unknown)", "fp": text(r.floor_plan), "cls": text(r.failure_class) or "unknown",
            "success": ok(r.success), "em": ok(r.full_acc), "goal": text(r.goal) or "", "context": context,
            "generated": r.generated if isinstance(r.generated, str) and r.generated != r.parsed_plan else None,
            # an llm's or a file's answer as it came, how it was read, and the sentences the reader skipped
            "answer": text(getattr(r, "completion", None)), "form": text(getattr(r, "answer_form", None)),
            "skipped": [str(e) for e in (getattr(r, "answer_errors", None) if getattr(r, "answer_errors", None)
                                         is not None else [])],
            "pred": pred, "truth": truth, "aligned": aligned, "steps": steps, "turns": turns,
            "start": list(r.start_pose) if r.start_pose is not None and len(r.start_pose) else None,
            "touched": list(touched.values()), "reason": text(r.failure_reason) or "", "error": text(r.error),
            "extra": None if r.extra_steps is None or pd.isna(r.extra_steps) else int(r.extra_steps),
            "missing": None if r.missing_steps is None or pd.isna(r.missing_steps) else int(r.missing_steps)}


def _png(path: Path) -> str:
    return "data:image/png;base64," + base64.b64encode(path.read_bytes()).decode() if path.is_file() else ""


def write_html(runs: dict[str, pd.DataFrame], run_dirs: list[str], tables: list[tuple[str, pd.DataFrame]],
               plots: list[Path], out_dir: Path, layouts: str | None = None) -> Path:
    """report.html: the tables and plots, a sample list filterable by run, split, task type and failure class,
    and a page per sample (goal, context, aligned plans, step outcomes, a map of the floor plan and the path)."""
    samples, floor_plans, contexts = [], {}, {}
    for run, ((label, df), d) in enumerate(zip(runs.items(), run_dirs)):
        cfg = read_config(d)
        lay = layouts or cfg.get("layouts") or os.environ.get("ROBLM_LAYOUTS") or \
            (os.path.join(os.environ["ROBLM_ALFRED"], "layouts") if os.environ.get("ROBLM_ALFRED") else None)
        ctx = _contexts(cfg.get("data"), cfg.get("context") if df.planner.iloc[0] in ("roblm", "llm") else None,
                        bool(cfg.get("symbols")))
        # a run written before these columns existed shows without them
        df = df.assign(**{c: None for c in NEWER if c not in df})
        for r in df.itertuples():
            if lay and r.floor_plan and r.floor_plan not in floor_plans:
                floor_plans[r.floor_plan] = _floor_plan(lay, r.floor_plan)
            c = ctx.get((r.split, r.trial_id, int(r.annotation)))
            ck = None
            if c:   # the annotations of a trajectory share a context: stored once
                ck = contexts.setdefault(c, len(contexts))
            samples.append(_sample(len(samples), run, r, ck))
    data = {"runs": [{"label": label, "dir": d} for label, d in zip(runs, run_dirs)], "samples": samples,
            "contexts": list(contexts), "floor_plans": floor_plans,
            "classes": list(FAILURE_CLASSES) + ["unknown"], "descriptions": DESCRIPTIONS}
    blob = embedded_json(data)
    body = "".join(f"<h3>{html.escape(t)}</h3>" + df.to_html(index=False, float_format=lambda v: f"{v:.3f}",
                                                             na_rep="–", border=0, classes="tbl")
                   for t, df in tables)
    imgs = "".join(f'<img alt="{html.escape(p.stem)}" src="{_png(p)}">' for p in plots if p.is_file())
    page = (ASSETS / "report.html").read_text()
    page = page.replace("/*STYLE*/", (ASSETS / "report.css").read_text())
    page = page.replace("/*SCRIPT*/", (ASSETS / "report.js").read_text())
    page = page.replace("<!--TABLES-->", body).replace("<!--PLOTS-->", imgs)
    page = page.replace("<!--RUNS-->", ", ".join(f"<code>{html.escape(d)}</code>" for d in run_dirs))
    page = page.replace("/*DATA*/", blob)
    path = out_dir / "report.html"
    storage.write_bytes(path, page.encode())
    return path
