"""Several checkpoints decoding as one model: each next token is chosen from the mean of their log-probabilities."""
from __future__ import annotations

from pathlib import Path
from types import SimpleNamespace

import torch

from roblm.errors import UserError
from roblm.planners.lm.model import LoadedModel, load_checkpoint


class EnsembleCache:
    """One key/value cache per member, reordered together (roblm's loop repeats prompts and drops finished rows)."""

    def __init__(self, caches: list):
        self.caches = caches

    def batch_repeat_interleave(self, n: int) -> None:
        for c in self.caches:
            c.batch_repeat_interleave(n)

    def batch_select_indices(self, indices: torch.Tensor) -> None:
        for c in self.caches:
            c.batch_select_indices(indices)


class Ensemble:
    """Causal LMs over one tokenizer, called as roblm's loop calls a model; the logits returned are the mean of the
    members' log-softmax (a product of experts: each token's geometric-mean probability, renormalised by softmax)."""

    def __init__(self, models: list):
        self.models = models

    @property
    def device(self) -> torch.device:
        return self.models[0].device

    def eval(self) -> Ensemble:
        for m in self.models:
            m.eval()
        return self

    def to(self, device) -> Ensemble:
        for m in self.models:
            m.to(device)
        return self

    def new_cache(self, layer_cache) -> EnsembleCache:
        return EnsembleCache([layer_cache() for _ in self.models])

    def __call__(self, cache: EnsembleCache, **kw) -> SimpleNamespace:
        lps = [torch.log_softmax(m(cache=c, **kw).logits.float(), dim=-1) for m, c in zip(self.models, cache.caches)]
        return SimpleNamespace(logits=torch.stack(lps).mean(0))


def load_models(folders: list[str]) -> tuple[LoadedModel, dict]:
    """One checkpoint as it is, or several as an Ensemble (they must share the first one's tokenizer); and the
    first one's training settings."""
    loaded = [load_checkpoint(f) for f in folders]
    (first, training), rest = loaded[0], [m for m, _ in loaded[1:]]
    if not rest:
        return first, training
    vocab = first.tokenizer.get_vocab()
    for f, m in zip(folders[1:], rest):
        if m.tokenizer.get_vocab() != vocab:
            raise UserError(f"{f}: its tokenizer differs from {folders[0]}'s: an ensemble's checkpoints share one")
    return LoadedModel(Ensemble([first.model, *(m.model for m in rest)]), first.tokenizer,
                       ",".join(str(Path(f)) for f in folders)), training
