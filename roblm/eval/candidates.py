"""Feasibility-checked decoding (`--select feasible`), with `--greedy-first` the loop between a shard's workers."""
from __future__ import annotations

from dataclasses import replace

from roblm.planners.base import Planned


def select(rows: list[dict], planned: list[Planned], cfg, planner, sim, call=lambda f, *a: f(*a)) -> list[Planned]:
    """Per sample, the candidate `sim.select` chooses. With `cfg.greedy_first`, `planned` holds each sample's
    greedy plan: it is executed first, and only where one of its steps fails are the other N-1 candidates
    decoded (`planner.more_candidates`) and the choice made over all N, greedy plan first. The rule is the
    one `select_feasible` applies to N candidates; the decoding of N is spent only where it can change the choice.
    The loop, like the choice, reads only which steps the simulator could execute, never the goal."""
    chosen = call(sim.select, rows, planned)
    if not cfg.greedy_first:
        return chosen
    need = [i for i, p in enumerate(chosen) if p.texts and not p.failure and not p.fields.get("error")
            and not p.fields.get("chosen_feasible")]
    if not need:
        return chosen
    more = call(planner.more_candidates, [rows[i] for i in need])
    # select() counts a sample's planner time as `seconds` per candidate: the greedy plan's and the rest's, shared
    both = [replace(planned[i], texts=planned[i].texts + m.texts,
                    seconds=(planned[i].seconds + m.seconds * len(m.texts)) / (1 + len(m.texts)),
                    fields=joined(planned[i].fields, m.fields, chosen[i].fields)) for i, m in zip(need, more)
            if not m.fields.get("error")]
    failed = {i: m for i, m in zip(need, more) if m.fields.get("error")}
    need = [i for i in need if i not in failed]
    out = list(chosen)
    for i, m in failed.items():   # its other candidates could not be had: an error row saying why
        out[i] = replace(chosen[i], texts=[], fields=chosen[i].fields | m.fields)
    if need:
        for i, p in zip(need, call(sim.select, [rows[i] for i in need], both)):
            out[i] = p
    return out


COUNTERS = ("prompt_tokens", "completion_tokens", "llm_seconds", "llm_retries", "llm_cache_hits")


def joined(first: dict, rest: dict, chosen: dict) -> dict:
    """A sample's fields over all its candidates: the first selection's, each answer's own columns in candidate
    order, an LLM's counts summed."""
    out = dict(chosen)
    a, b = first.get("per_text") or {}, rest.get("per_text") or {}
    if a or b:
        out["per_text"] = {c: list(a.get(c, [None] * 1)) + list(b.get(c, [])) for c in {*a, *b}}
    for c in COUNTERS:
        if first.get(c) is not None or rest.get(c) is not None:
            out[c] = (first.get(c) or 0) + (rest.get(c) or 0)
    return out
