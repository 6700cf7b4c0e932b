"""Batched greedy generation throughput on this CPU, per trained checkpoint (its own context mode), and what
the relation symbols do to sequence length: `python benchmarks/generation_bench.py NAME=CHECKPOINT ...`."""
from __future__ import annotations

import os
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import torch

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from benchmarks.common import ROOT, save  # noqa: E402
from roblm.eval.scoring import scene_words  # noqa: E402
from roblm.dataset.samples import domain_words
from roblm.planners.lm.generate import GenerationConfig, generate  # noqa: E402
from roblm.planners.lm.model import load_checkpoint  # noqa: E402
from roblm.dataset.prepare import context_column  # noqa: E402

DATA = os.environ.get("ROBLM_DATA", str(ROOT / "results" / "demo" / "data"))
N = int(os.environ.get("BENCH_PROMPTS", 512))
THREADS = int(os.environ.get("BENCH_THREADS", os.cpu_count() or 1))
PAPER = {"none": 1.0, "full": 0.2}   # plans/s, RTX 2080 SUPER


def throughput(m, rows, col, constrained: bool, batch: int) -> dict:
    prompts = [(r["goal"], r[col] if col else "") for r in rows]
    words = None
    if constrained:   # as roblm.planners.lm.generate.generate_for: the scene's words with context, the domain's without
        words = [scene_words(r) for r in rows] if col else [domain_words(rows)] * len(rows)
    cfg = GenerationConfig("greedy", constrained=constrained, batch_size=batch)
    generate(m, prompts[:batch], cfg, words[:batch] if words else None)   # warm-up: one batch
    g = generate(m, prompts, cfg, words)
    return {"plans_per_s": round(len(rows) / g.seconds, 1), "seconds": round(g.seconds, 2),
            "prompt_tokens_mean": round(float(np.mean(g.prompt_tokens)), 1),
            "new_tokens_mean": round(g.tokens / len(rows), 1)}


def symbol_lengths(ckpts: dict) -> dict:
    """Tokens per context, scene_graph and full, as words, as symbols, and as symbols with the 64 symbol tokens."""
    df = pd.read_parquet(Path(DATA) / "valid_unseen.parquet").head(N)
    out = {}
    for name, ck in ckpts.items():
        m, tr = load_checkpoint(ck)
        tok = m.tokenizer
        has = tr.get("symbol_tokens", False)
        for mode in ("scene_graph", "full"):
            for sym in (False, True):
                col = context_column(mode, sym)
                n = np.mean([len(tok.encode(t, add_special_tokens=False)) for t in df[col]])
                out.setdefault(f"{mode}_{'symbols' if sym else 'words'}", {})[
                    f"{name} ({'with' if has else 'no'} symbol tokens)"] = round(float(n), 1)
    return out


def main() -> None:
    torch.set_num_threads(THREADS)
    ckpts = dict(a.split("=", 1) for a in sys.argv[1:])
    rows = pd.read_parquet(Path(DATA) / "valid_unseen.parquet").head(N).to_dict("records")
    result = {"prompts": len(rows), "split": "valid_unseen", "threads": THREADS, "decoding": "greedy",
              "paper_plans_per_s": PAPER, "models": {}}
    for name, ck in ckpts.items():
        m, tr = load_checkpoint(ck)
        col = context_column(tr.get("context", "none"), tr.get("symbols", False))
        r = {"checkpoint": ck, "context": tr.get("context"), "symbols": tr.get("symbols"),
             "symbol_tokens": tr.get("symbol_tokens"), "preset": tr.get("model_config"),
             "train_seconds": tr.get("seconds")}
        for batch in (1, 64):
            r[f"batch_{batch}"] = throughput(m, rows if batch > 1 else rows[:64], col, False, batch)
        r["batch_64_constrained"] = throughput(m, rows, col, True, 64)
        result["models"][name] = r
    result["context_tokens_mean"] = symbol_lengths(ckpts)
    save(os.environ.get("BENCH_NAME", "generation"), result)


if __name__ == "__main__":
    main()
