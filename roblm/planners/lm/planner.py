"""The RobLM planner: a checkpoint from `roblm train`, decoding plans for batches of sample rows."""
from __future__ import annotations

import os
from collections import OrderedDict
from dataclasses import astuple, replace

from roblm import storage
from roblm.dataset.samples import FIRST_COLUMN, STEPS_COLUMN, context_column, splits_domain
from roblm.planners.base import Planned, Planner
from roblm.planners.lm.options import GenerationConfig


_MODELS: dict = {}
# Generations this process made, by everything they depend on: configurations of a sweep (or jobs on a warm actor)
# that ask for the same batch get the same plans and the seconds they took (replanning's first plan is the
# constrained greedy one, --greedy-first with and without replanning decode the same candidates).
_GENERATED: OrderedDict = OrderedDict()
GENERATED_KEPT = 256   # batches


def loaded_model(folders: tuple[str, ...], device: str):
    """The checkpoint(s) loaded once per process and device: the planners of a sweep's configurations that decode
    with the same checkpoints share one copy (generation leaves the weights as they are)."""
    # a folder trained again at the same path is another model: its weights file's time and size say so
    weights = [os.path.join(f, "model.safetensors") for f in folders]
    key = (folders, device, tuple((os.stat(w).st_mtime_ns, os.stat(w).st_size) for w in weights if os.path.exists(w)))
    if key not in _MODELS:
        from roblm.planners.lm.ensemble import load_models
        m, _ = load_models(list(folders))
        m.model.to(device)
        _MODELS[key] = m
    return _MODELS[key]


class RobLMPlanner(Planner):
    """Loads its checkpoint(s) once (on the GPU where there is one) and generates with the run's decoding."""

    name = "roblm"

    def __init__(self, cfg, world=None, threads: int | None = None, device: str | None = None):
        super().__init__(cfg, world)
        # torch loads here, in whatever process plans with a model: simulator actors and shard tasks start without it
        import torch

        if threads:
            torch.set_num_threads(threads)
        self.device = device or ("cuda" if torch.cuda.is_available() else "cpu")
        self.m = loaded_model(tuple(storage.local(c) for c in (cfg.checkpoint, *cfg.ensemble)), self.device)
        self.col = context_column(cfg.context, cfg.symbols)
        self.gen = GenerationConfig(cfg.decoding, cfg.num_samples, cfg.top_k, cfg.top_p, cfg.num_beams, cfg.constrained,
                                    cfg.batch_size, cfg.max_new_tokens, cfg.seed,
                                    rank=cfg.select == "feasible", decoder=cfg.decoder)   # "the highest-ranked executable candidate"
        # what a constrained no-context model may name: the object words of every scene of the run's splits
        self.domain = splits_domain(cfg.data, cfg.splits) if cfg.constrained or cfg.replan else frozenset()
        # continuations after a failed step: greedy, constrained (the ban needs the grammar)
        self.continuation = replace(self.gen, decoding="greedy", num_samples=1, constrained=True)
        # --greedy-first: the greedy plan, then the other N-1 candidates where one of its steps fails
        self.first = replace(self.gen, decoding="greedy", num_samples=1) if cfg.greedy_first else self.gen
        self.rest = replace(self.gen, num_samples=max(1, cfg.num_samples - 1))

    def plan(self, rows: list[dict]) -> list[Planned]:
        return self._planned(rows, self.first)

    def more_candidates(self, rows: list[dict]) -> list[Planned]:
        """--greedy-first: per row, the N-1 candidates after its greedy plan (the run's decoding, ranked)."""
        return self._planned(rows, self.rest)

    def _generate(self, rows: list[dict], gen: GenerationConfig, prefixes=None, bans=None):
        """generate_for, or what this process generated for the very same request."""
        from roblm.planners.lm.generate import generate_for
        key = (id(self.m), astuple(gen), self.col, self.cfg.instructions, self.domain, prefixes and tuple(prefixes),
               bans and tuple(bans), tuple((r["split"], r["trial_id"], r["annotation"], r.get("goal"),
                                            r.get(self.col) if self.col else None, r.get(STEPS_COLUMN), r.get(FIRST_COLUMN),
                                            r.get("context_scene_knowledge_words")) for r in rows))
        if key in _GENERATED:
            _GENERATED.move_to_end(key)
            texts, seconds = _GENERATED[key]
            return [list(t) for t in texts], seconds
        texts, seconds = generate_for(self.m, rows, self.col, gen, self.domain, self.cfg.instructions, prefixes, bans)
        _GENERATED[key] = ([list(t) for t in texts], seconds)
        while len(_GENERATED) > GENERATED_KEPT:
            _GENERATED.popitem(last=False)
        return texts, seconds

    def _planned(self, rows: list[dict], gen: GenerationConfig) -> list[Planned]:
        texts, seconds = self._generate(rows, gen)
        per = seconds / max(1, sum(len(t) for t in texts))
        return [Planned(list(t), per) for t in texts]

    def continue_plans(self, rows: list[dict], prefixes: list[str], bans: list) -> tuple[list[str], float]:
        """Per row, its plan continued after `prefix` (the steps carried out) without the banned failed step."""
        texts, seconds = self._generate(rows, self.continuation, prefixes, bans)
        return [f"{p} {t[0]}".strip() for p, t in zip(prefixes, texts)], seconds
