"""Markdown tables of the decodings that use the simulator (issue 13) from benchmarks/results/decoding/*.json
(`roblm evaluate --summary-json` of <model>_<mode>_<split>)."""
from __future__ import annotations

import json
import sys
from pathlib import Path

DIR = Path(__file__).resolve().parent / "results" / "decoding"
MODELS = [("none", "no context"), ("sg", "scene graph"), ("steps", "steps + scene graph"),
          ("steps10", "steps + scene graph, 10 epochs"),
          ("sgi", "scene graph in (`scene_graph_in`), 6 epochs"), ("sgi10", "scene graph in, 10 epochs"),
          ("small", "scene graph in, `small` preset, 6 epochs"),
          ("ens2t", "scene graph in, ensemble: 10 epochs + 6 epochs"),
          ("ens2", "scene graph in, ensemble: 10 epochs + small"),
          ("ens3", "scene graph in, ensemble: 10 epochs + small + 6 epochs")]
MODES = [("greedy", "greedy"), ("constrained", "constrained"), ("replan2", "constrained + replan R=2"),
         ("replan4", "constrained + replan R=4"), ("feasible8", "feasible N=8 (sampled)"),
         ("feasible8_replan2", "feasible N=8 (sampled) + replan R=2"), ("gf8", "feasible N=8, greedy first"),
         ("gf8_replan2", "feasible N=8, greedy first + replan R=2"), ("beam8", "feasible N=8 (beams)"),
         ("beam8_replan2", "feasible N=8 (beams) + replan R=2")]


def cell(b: dict, kind: str, metric: str) -> str:
    if kind == "micro":
        m = b["micro"].get(metric)
        return f"{m['value']:.3f} [{m['ci95'][0]:.3f}, {m['ci95'][1]:.3f}]" if m else "-"
    v = b["mean_over_task_types"].get(metric)
    return f"{v:.3f}" if v is not None else "-"


def table(split: str) -> str:
    out = [f"{split}: plan exact match and task success (`visible`), per sample (micro, 95% bootstrap interval) and "
           "mean over task types (macro); replanned: share of samples with at least one replan",
           "", "| model | decoding | exact match micro | exact match macro | success micro | success macro | "
           "action / argument acc. (macro) | replanned |", "|---|---|---|---|---|---|---|---|"]
    for m, mname in MODELS:
        for mode, dname in MODES:
            f = DIR / f"{m}_{mode}_{split}.json"
            if not f.is_file():
                continue
            s = json.loads(f.read_text())
            b = s["by_split"][split]
            rp, mt = b.get("replanning"), b["mean_over_task_types"]
            out.append(f"| {mname} | {dname} | {cell(b, 'micro', 'full_acc')} | {cell(b, 'macro', 'full_acc')} | "
                       f"{cell(b, 'micro', 'success')} | {cell(b, 'macro', 'success')} | "
                       f"{mt['action_acc']:.3f} / {mt['argument_acc']:.3f} | "
                       + (f"{rp['samples_replanned']:.3f} |" if rp else "- |"))
    return "\n".join(out)


if __name__ == "__main__":
    for split in sys.argv[1:] or ["valid_seen", "valid_unseen"]:
        print(table(split) + "\n")
