"""The llm planner: samples/s through `transformers serve` (concurrency 1, 4, 16) against the same checkpoint in
this process (the llm planner's hf backend, and roblm's own planner), in one run; prompt tokens at 0, 3 and 9 shots.

    python benchmarks/llm_bench.py                      # the sample: prepared and a tiny model trained if missing
    ROBLM_DATA=results/demo/data ROBLM_CHECKPOINT=results/demo/model-none python benchmarks/llm_bench.py

The checkpoint and data it makes are kept under results/bench/ (not /tmp), so the figures can be made again."""
from __future__ import annotations

import os
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from benchmarks.common import ALFRED, ROOT, save  # noqa: E402
from roblm.eval.config import EvalConfig  # noqa: E402
from roblm.eval.execute import run_local  # noqa: E402
from benchmarks.servers import Served  # noqa: E402

WORK = ROOT / "results" / "bench" / "llm"
SPLITS = ("valid_seen", "valid_unseen")
MAX_NEW_TOKENS = 64


def data_and_checkpoint() -> tuple[Path, Path]:
    data = Path(os.environ.get("ROBLM_DATA", WORK / "data"))
    ckpt = Path(os.environ.get("ROBLM_CHECKPOINT", WORK / "ckpt"))
    if not (data / "valid_seen.parquet").is_file():
        from roblm.dataset.prepare import PrepareOptions, prepare
        prepare(PrepareOptions(str(ALFRED / "sample"), str(ALFRED / "layouts"), str(data), progress=False))
    if not (ckpt / "model.safetensors").is_file():
        from roblm.planners.lm.train import TrainOptions, train
        train(TrainOptions(str(data), str(ckpt), model_config="tiny", vocab_size=500, epochs=30, lr=3e-3, batch_size=8,
                           progress=False, threads=2, card_samples=0))
    return data, ckpt


def timed(cfg: EvalConfig, name: str) -> dict:
    out = WORK / "runs"
    t0 = time.perf_counter()
    info = run_local(cfg, out, f"{name}-{int(time.time() * 1000)}")
    wall = time.perf_counter() - t0
    df = pd.read_parquet(Path(info.out) / "samples")
    return {"samples": len(df), "errors": int(df.error.notna().sum()), "seconds": round(wall, 2),
            "samples_per_s": round(len(df) / wall, 2), "generated": df.sort_values(["split", "trial_id", "annotation"])
            .generated.tolist()}


def main() -> None:
    data, ckpt = data_and_checkpoint()
    base = dict(data=str(data), alfred=None, layouts=None, splits=SPLITS, simulate=False, shard_size=64,
                max_new_tokens=MAX_NEW_TOKENS)
    server = Served(ckpt, WORK / "serve.log")
    WORK.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    server.start()
    start_s = time.perf_counter() - t0
    runs = {}
    try:
        for c in (1, 4, 16):
            llm = {"endpoint": server.endpoint, "llm_model": str(ckpt), "llm_cache": "off", "concurrency": c}
            runs[f"served, concurrency {c}"] = timed(EvalConfig(planner="llm", llm=llm, **base), f"served{c}")
    finally:
        server.stop()
    runs["in-process, llm planner (hf backend, batch 64)"] = timed(EvalConfig(
        planner="llm", llm={"llm_backend": "hf", "llm_model": str(ckpt), "llm_cache": "off"}, **base), "hf")
    runs["in-process, roblm planner (its own loop, batch 64)"] = timed(EvalConfig(
        planner="roblm", checkpoint=str(ckpt), **base), "roblm")
    ref = runs["in-process, roblm planner (its own loop, batch 64)"]["generated"]
    for r in runs.values():
        r["same_as_roblm"] = round(float(np.mean([a == b for a, b in zip(r.pop("generated"), ref)])), 4)
    tokens = prompt_tokens(data, ckpt)
    save("llm", {"data": str(data), "checkpoint": str(ckpt), "max_new_tokens": MAX_NEW_TOKENS,
                 "server_start_s": round(start_s, 1), "throughput": runs, "prompt_tokens": tokens})


def prompt_tokens(data: Path, ckpt: Path) -> dict:
    """Prompt tokens per sample of the fewshot template (chat messages joined as the server's completions text) at
    0, 3 and 9 shots, with no context and with the scene graph; the roblm template for comparison."""
    from types import SimpleNamespace

    from roblm.dataset.samples import load_samples
    from roblm.planners.llm.prompts import PromptBuilder
    from transformers import AutoTokenizer
    tok = AutoTokenizer.from_pretrained(ckpt)
    rows = [r for rs in load_samples(str(data), SPLITS).values() for r in rs]
    out = {}
    for context in ("none", "scene_graph"):
        cfg = SimpleNamespace(data=str(data), context=context, symbols=False, instructions="goal")
        for template, shots in (("roblm", 0), ("fewshot", 0), ("fewshot", 3), ("fewshot", 9)):
            b = PromptBuilder(cfg, template, shots, "completions")
            n = np.array([len(tok(b.build(r).text)["input_ids"]) for r in rows])
            out[f"{template}, {shots} shots, context {context}"] = {"mean": round(float(n.mean()), 1),
                                                                    "max": int(n.max())}
    return out


if __name__ == "__main__":
    main()
