"""Batched plan generation (greedy, top-k/top-p sampling, beam) with optional grammar-constrained decoding."""
from __future__ import annotations

import time
from dataclasses import dataclass, field

import torch
from transformers import Cache, LogitsProcessor, LogitsProcessorList
from transformers.cache_utils import DynamicLayer

from roblm.planners.base import Ban
from roblm.progress import progress as bar_for
from roblm.planners.lm.model import LoadedModel, encode_sample
from roblm.dataset.plan import parse_plan
from roblm.planners.lm.decoder import Constraint, decode, sample_tokens
from roblm.planners.lm.ensemble import Ensemble
from roblm.planners.lm.grammar import ArgWords, PlanGrammar
from roblm.planners.lm.options import DECODINGS, GenerationConfig
from roblm.dataset.samples import prompt, scene_words


class ConstrainedPlans(LogitsProcessor):
    """Masks every token the plan grammar does not admit; arguments limited to each sample's allowed words (and
    banned step, `args`); a sample may start at step k (its plan's first k steps are in the prompt)."""

    def __init__(self, grammar: PlanGrammar, args: list[ArgWords], rows_per_sample: int, starts: list[int]):
        self.g = grammar
        self.args = args
        self.starts = starts
        self.rows_per_sample = rows_per_sample
        self.prompt_len: int | None = None
        self.memo: dict[tuple, tuple] = {}

    def __call__(self, input_ids: torch.LongTensor, scores: torch.FloatTensor) -> torch.FloatTensor:
        if self.prompt_len is None:
            self.prompt_len = input_ids.shape[1]
        mask = torch.full_like(scores, float("-inf"))
        for r, row in enumerate(input_ids[:, self.prompt_len:].tolist()):
            i = r // self.rows_per_sample
            mask[r, self.g.allowed(self._walk(row, self.args[i], self.starts[i]), self.args[i])] = 0.0
        return scores + mask

    def _walk(self, row: list[int], args: ArgWords, start: int) -> tuple:
        # Keyed by the sample's words (and ban) too: two samples may share a prefix but not what they may name.
        key = (id(args),) + tuple(row)
        st = self.memo.get(key)
        if st is None:
            prev = self.g.start(start) if not row else self._walk(row[:-1], args, start)
            st = prev if not row else self.g.advance(prev, row[-1], args)
            self.memo[key] = st
        return st


class TopKTopPSampler(LogitsProcessor):
    """Top-k then nucleus (top-p) sampling as the last logits processor of a greedy search: the sampled token is
    the one left. The distribution of transformers' TopK and TopP warpers, drawn over the k best tokens instead
    of the whole vocabulary (its sort and torch.multinomial over every token took half of sampled decoding's
    time on CPU). `logprob`: per row, the log-likelihood of what it drew under the model's distribution (after
    the processors before it: the grammar), up to and with <EOS>; kept only with `track` (ranking needs it)."""

    def __init__(self, top_k: int, top_p: float, eos: int, track: bool = True):
        self.top_k, self.top_p, self.eos, self.track = top_k, top_p, eos, track
        self.logprob: torch.Tensor | None = None
        self._done: torch.Tensor | None = None

    def __call__(self, input_ids: torch.LongTensor, scores: torch.FloatTensor) -> torch.FloatTensor:
        tok = sample_tokens(scores, self.top_k, self.top_p)[:, None]
        if not self.track:
            return torch.full_like(scores, float("-inf")).scatter_(-1, tok, 0.0)
        if self.logprob is None:
            self.logprob = torch.zeros(scores.shape[0], dtype=torch.float64)
            self._done = torch.zeros(scores.shape[0], dtype=torch.bool)
        lp = torch.log_softmax(scores.float(), dim=-1).gather(-1, tok).squeeze(-1).double().cpu()
        self.logprob += torch.where(self._done, 0.0, lp)
        self._done |= tok.squeeze(-1).cpu() == self.eos
        return torch.full_like(scores, float("-inf")).scatter_(-1, tok, 0.0)


class InPlaceLayer(DynamicLayer):
    """A key/value cache layer written in place into buffers grown 128 positions at a time: DynamicLayer
    concatenates the whole cache for every new token, which took half of sampled decoding's time on CPU. Views
    of the filled part are returned; a method that replaces them (repeating rows, beam reordering) is adopted
    into new buffers at the next update."""

    GROW = 128
    _buf: tuple[torch.Tensor, torch.Tensor] | None = None
    _view: torch.Tensor | None = None

    def update(self, key_states: torch.Tensor, value_states: torch.Tensor, *args, **kwargs):
        if not self.is_initialized:
            self.lazy_initialization(key_states, value_states)
        n = self.keys.shape[-2] if self.keys.numel() else 0
        end = n + key_states.shape[-2]
        if self.keys is not self._view or end > self._buf[0].shape[-2]:
            shape = (*key_states.shape[:2], end + self.GROW, key_states.shape[-1])
            self._buf = (key_states.new_empty(shape), value_states.new_empty(shape))
            if n:
                self._buf[0][:, :, :n], self._buf[1][:, :, :n] = self.keys, self.values
        self._buf[0][:, :, n:end], self._buf[1][:, :, n:end] = key_states, value_states
        self.keys = self._view = self._buf[0][:, :, :end]
        self.values = self._buf[1][:, :, :end]
        return self.keys, self.values


def in_place_cache() -> Cache:
    return Cache(layer_class_to_replicate=InPlaceLayer)


@dataclass
class Generation:
    texts: list[list[str]]          # per sample, num_samples (or 1) plan texts
    seconds: float
    tokens: int = 0
    prompt_tokens: list[int] = field(default_factory=list)


def _left_padded(seqs: list[list[int]], pad: int) -> tuple[torch.Tensor, torch.Tensor]:
    """Token ids and attention mask of a batch, padded on the left to its longest sequence."""
    n = max(len(e) for e in seqs)
    ids = torch.full((len(seqs), n), pad, dtype=torch.long)
    att = torch.zeros((len(seqs), n), dtype=torch.long)
    for r, e in enumerate(seqs):
        ids[r, n - len(e):] = torch.tensor(e)
        att[r, n - len(e):] = 1
    return ids, att


def _decoded(tok, seq: list[int]) -> tuple[str, int]:
    """A generated sequence's text (up to <EOS>, padding dropped) and its number of new tokens."""
    if tok.eos_token_id in seq:
        seq = seq[:seq.index(tok.eos_token_id)]
    seq = [t for t in seq if t != tok.pad_token_id]
    return tok.decode(seq, skip_special_tokens=True).strip(), len(seq)


@torch.no_grad()
def generate(m: LoadedModel, prompts: list[tuple[str, ...]], cfg: GenerationConfig,
             words: list[frozenset[str]] | None = None, progress: bool = False,
             prefixes: list[str] | None = None, bans: list[Ban | None] | None = None) -> Generation:
    """Plans for (goal, context[, steps]) prompts, in input order; batched by prompt length with left padding.

    `prefixes`: per prompt, the plan's first steps (`0.A(x) 1.B(y)`, may be empty) after <BOS>: the texts returned
    continue them (from the next step number; constrained decoding starts its grammar there); `bans`: per prompt,
    a step constrained decoding must not write at its position."""
    if cfg.decoding not in DECODINGS:
        raise ValueError(f"decoding must be one of {DECODINGS}, not {cfg.decoding!r}")
    if cfg.constrained and words is None:
        raise ValueError("constrained decoding needs the allowed argument words of each sample")
    if bans and not cfg.constrained:
        raise ValueError("banned steps need constrained decoding")
    tok, model = m.tokenizer, m.model
    model.eval()
    enc = [encode_sample(tok, p[0], p[1], None, p[2] if len(p) > 2 else "")[0] for p in prompts]
    starts = [0] * len(prompts)
    for i, pre in enumerate(prefixes or []):
        if pre:   # the tokenizer isolates spaces, so "<prefix> " then the continuation tokenizes as the whole plan
            enc[i] = enc[i] + tok.encode(pre + " ", add_special_tokens=False)
            starts[i] = len(parse_plan(pre).plan.steps)
    order = sorted(range(len(enc)), key=lambda i: (len(enc[i]), i))
    # plans returned per prompt: sampling and beam search give num_samples each (beam: the best of its beams)
    n_ret = cfg.num_samples if cfg.decoding in ("sample", "beam") else 1
    beams = max(cfg.num_beams, cfg.num_samples)
    out: list[list[str]] = [[] for _ in prompts]
    grammar = PlanGrammar(tok) if cfg.constrained else None
    torch.manual_seed(cfg.seed)
    t0 = time.perf_counter()
    new_tokens = 0
    for k in bar_for(range(0, len(order), cfg.batch_size), desc="generate", enabled=progress):
        idx = order[k:k + cfg.batch_size]
        ids, att = _left_padded([enc[i] for i in idx], tok.pad_token_id)
        rows_per = beams if cfg.decoding == "beam" else n_ret
        constraint = Constraint(grammar, [ArgWords(grammar, words[i], bans[i] if bans else None) for i in idx],
                             [starts[i] for i in idx]) if grammar is not None else None
        if cfg.decoding != "beam" and cfg.decoder == "roblm":
            cache = model.new_cache(in_place_cache) if isinstance(model, Ensemble) else in_place_cache()
            d = decode(model, ids, att, cache, n_ret, cfg.max_new_tokens, tok.eos_token_id,
                       tok.pad_token_id, (cfg.top_k, cfg.top_p) if cfg.decoding == "sample" else None, cfg.rank,
                       constraint)
            seqs, logprob = d.tokens, d.logprob
        elif isinstance(model, Ensemble):
            raise ValueError("an ensemble of checkpoints decodes with roblm's loop only (greedy or sample, "
                             "decoder roblm)")
        else:
            seqs, logprob = _transformers_generate(model, ids, att, cfg, n_ret, beams, rows_per, constraint, tok)
        for r, seq in enumerate(seqs):
            text, n_new = _decoded(tok, seq)
            new_tokens += n_new
            out[idx[r // n_ret]].append(text)
        if cfg.rank and logprob is not None:   # most likely first (stable)
            for j, i in enumerate(idx):
                lps = logprob[j * n_ret:(j + 1) * n_ret].tolist()
                out[i] = [out[i][r] for r in sorted(range(n_ret), key=lambda r: -lps[r])]
    return Generation(out, time.perf_counter() - t0, new_tokens, [len(e) for e in enc])


def _transformers_generate(model, ids, att, cfg: GenerationConfig, n_ret: int, beams: int, rows_per: int,
                           constraint: Constraint | None, tok) -> tuple[list[list[int]], torch.Tensor | None]:
    """transformers' `generate` with the grammar and the sampler as logits processors: beam search, and the
    reference the own loop is checked against (`--decoder transformers`)."""
    n = ids.shape[1]
    kw = dict(max_new_tokens=cfg.max_new_tokens, eos_token_id=tok.eos_token_id, pad_token_id=tok.pad_token_id)
    processors = LogitsProcessorList()
    if cfg.decoding == "beam":
        kw |= dict(do_sample=False, num_beams=beams, num_return_sequences=n_ret)
    else:   # greedy search; sampling: each prompt's N rows side by side, the sampler the last processor
        kw |= dict(do_sample=False, num_beams=1)
    if constraint is not None:
        processors.append(ConstrainedPlans(constraint.grammar, constraint.args, rows_per, constraint.starts))
    sampler = TopKTopPSampler(cfg.top_k, cfg.top_p, tok.eos_token_id, cfg.rank) if cfg.decoding == "sample" else None
    if sampler is not None:
        processors.append(sampler)
    kw["logits_processor"] = processors
    if cfg.decoding != "beam":   # (beam search reorders its cache every step: no gain in place)
        # sampling: each prompt's cache computed once for its N rows
        kw["cache"] = shared_prompt_cache(model, ids, att, n_ret) if n_ret > 1 and n > 1 else in_place_cache()
        ids, att = ids.repeat_interleave(n_ret, 0), att.repeat_interleave(n_ret, 0)
    # the model may sit on a GPU (generation actors move it there): inputs go where it is
    gen = model.generate(input_ids=ids.to(model.device), attention_mask=att.to(model.device), **kw)[:, n:]
    return gen.tolist(), sampler.logprob if sampler is not None else None


def shared_prompt_cache(model, ids: torch.Tensor, att: torch.Tensor, n: int):
    """The prompts' key/value cache computed once and repeated for each prompt's n sampled rows (all but the
    last prompt token, which generation feeds): the same plans as computing it n times, in 2/3 of the time for
    scene-graph prompts on CPU."""
    pos = (att.cumsum(-1) - 1).masked_fill(att == 0, 1)   # as generation numbers left-padded positions
    cache = in_place_cache()
    model(input_ids=ids[:, :-1].to(model.device), attention_mask=att[:, :-1].to(model.device),
          position_ids=pos[:, :-1].to(model.device), cache=cache, use_cache=True)
    cache.batch_repeat_interleave(n)
    return cache


def generate_for(m: LoadedModel, rows: list[dict], col: str | None, cfg: GenerationConfig,
                 domain: frozenset[str], instructions: str = "goal", prefixes: list[str] | None = None,
                 bans: list[Ban | None] | None = None) -> tuple[list[list[str]], float]:
    """Generations for prepared rows: constrained arguments are the scene's words with context, the domain's without;
    with `prefixes`, continuations of those plans (see `generate`)."""
    prompts = [prompt(r, col, instructions) for r in rows]
    words = [scene_words(r) if col else domain for r in rows] if cfg.constrained else None
    g = generate(m, prompts, cfg, words, prefixes=prefixes, bans=bans)
    return g.texts, g.seconds
