"""Replanning after a failed step (`--replan R`): the loop between a shard's planner and simulator workers."""
from __future__ import annotations

from dataclasses import replace

from roblm.planners.base import Ban, Planned


def replan(rows: list[dict], planned: list[Planned], cfg, planner, sim, call=lambda f, *a: f(*a)) -> list[Planned]:
    """Execute each sample's plan step by step; where a step fails, keep the steps carried out before it and ask
    the planner for the rest again, that step banned at its position; at most `cfg.replan` times a sample.

    The loop sees only what a robot sees, which step failed and why (`sim.first_failures`); the goal is checked
    once, when the final plan is scored. Each returned Planned holds the final plan, the instances of its steps
    carried out before the last replan (`executed`), and `replans`: every replan's failed step, reason and plan."""
    texts = [p.texts[0] if p.texts and not p.failure and not p.fields.get("error") else None for p in planned]
    executed: list[list[dict]] = [[] for _ in rows]
    history: list[list[dict]] = [[] for _ in rows]
    seconds = [0.0 for _ in rows]
    active = [i for i, t in enumerate(texts) if t is not None]
    failed: dict[int, dict] = {}   # samples whose failure the simulator could not find: error rows, naming why
    for _ in range(cfg.replan):
        if not active:
            break
        fails = call(sim.first_failures, [rows[i] for i in active], [texts[i] for i in active],
                     [executed[i] for i in active])
        failed.update({i: f for i, f in zip(active, fails) if f is not None and "error" in f})
        need = [(i, f) for i, f in zip(active, fails) if f is not None and "error" not in f]
        if not need:
            break
        new, secs = call(planner.continue_plans, [rows[i] for i, _ in need], [f["prefix"] for _, f in need],
                         [Ban(f["ban"]["step"], f["ban"]["action"], tuple(f["ban"]["args"])) for _, f in need])
        for (i, f), text in zip(need, new):
            history[i].append({"step": f["step"], "action": f["action"], "args": f["args"], "reason": f["reason"],
                               "banned": f"{f['ban']['step']}.{f['ban']['action']}({','.join(f['ban']['args'])})",
                               "plan": text})
            executed[i], texts[i] = f["executed"], text
            seconds[i] += secs / len(need)
        active = [i for i, _ in need]
    out = []
    for i, (p, text, done, hist, s) in enumerate(zip(planned, texts, executed, history, seconds)):
        if i in failed:
            out.append(replace(p, texts=[], fields=p.fields | failed[i] | {"replans": hist, "n_replans": len(hist)}))
            continue
        if text is None:   # nothing to execute (no plan, a planner failure or an error): as it was
            out.append(replace(p, fields=p.fields | {"replans": [], "n_replans": 0}))
            continue
        out.append(replace(p, texts=[text], executed=done or None, fields=p.fields | {
            "initial_plan": p.texts[0], "replans": hist, "n_replans": len(hist), "replan_seconds": s}))
    return out
