"""Batched plan generation (greedy, top-k/top-p sampling, beam) with optional grammar-constrained decoding."""
from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Sequence

import torch
from tqdm import tqdm
from transformers import LogitsProcessor, LogitsProcessorList

from roblm.alfred.trajectories import HIGH_ACTIONS
from roblm.planners.lm.model import LoadedModel, encode_sample
from roblm.dataset.plan import ARITY
from roblm.planners.lm.options import DECODINGS, GenerationConfig
from roblm.dataset.samples import prompt, scene_words

MAX_STEPS = 20             # ALFRED plans have at most 17 steps (NoOp dropped)


def _trie(seqs: dict[str, list[int]]) -> dict:
    root: dict = {}
    for value, ids in seqs.items():
        node = root
        for t in ids:
            node = node.setdefault(t, {})
        node[None] = value
    return root


class PlanGrammar:
    """The plan grammar over token ids: `N.Action(arg[,arg])` steps separated by spaces, then <EOS>.

    Relies on the tokenizer isolating punctuation and digits (roblm.planners.lm.model.train_tokenizer does; for other
    tokenizers `check` says whether the pieces tokenize the same in context)."""

    def __init__(self, tok, actions: Sequence[str] = HIGH_ACTIONS):
        self.tok = tok
        one = lambda s: self._single(s)
        self.dot, self.lp, self.rp, self.comma, self.space = one("."), one("("), one(")"), one(","), one(" ")
        self.digits = [one(str(d)) for d in range(10)]
        self.eos = tok.eos_token_id
        self.actions = _trie({a: self._ids(a) for a in actions})
        self._arg_tries: dict[frozenset[str], dict] = {}

    def _ids(self, s: str) -> list[int]:
        return self.tok.encode(s, add_special_tokens=False)

    def _single(self, s: str) -> int:
        ids = self._ids(s)
        if len(ids) != 1:
            raise ValueError(f"tokenizer splits {s!r} into {len(ids)} tokens: constrained decoding needs roblm's tokenizer")
        return ids[0]

    def args(self, words: frozenset[str]) -> dict:
        t = self._arg_tries.get(words)
        if t is None:
            t = self._arg_tries[words] = _trie({w: self._ids(w) for w in sorted(words)})
        return t

    # State: (phase, step, node, action, n_args). Phases: num, act, lp, arg, after_rp, end.
    def start(self) -> tuple:
        return ("num", 0, str(0), None, 0)

    def allowed(self, state: tuple, args: dict) -> list[int]:
        phase, k, node, action, n = state
        if phase == "num":
            return [self.digits[int(node[0])]] if node else [self.dot]
        if phase == "act":
            return [t for t in node if t is not None]
        if phase == "lp":
            return [self.lp]
        if phase == "arg":
            out = [t for t in node if t is not None]
            if None in node:
                out.append(self.comma if n + 1 < ARITY[action] else self.rp)
            return out
        if phase == "after_rp":
            return [self.eos] if k + 1 >= MAX_STEPS else [self.space, self.eos]
        return [self.eos]

    def advance(self, state: tuple, t: int, args: dict) -> tuple:
        phase, k, node, action, n = state
        if phase == "num":
            return ("num", k, node[1:], None, 0) if node else ("act", k, self.actions, None, 0)
        if phase == "act":
            child = node[t]
            return ("lp", k, None, child[None], 0) if None in child and len(child) == 1 else ("act", k, child, None, 0)
        if phase == "lp":
            return ("arg", k, args, action, 0)
        if phase == "arg":
            if t in node:
                return ("arg", k, node[t], action, n)
            if t == self.comma:
                return ("arg", k, args, action, n + 1)
            return ("after_rp", k, None, action, n)
        if phase == "after_rp":
            return ("num", k + 1, str(k + 1), None, 0) if t == self.space else ("end", k, None, None, 0)
        return state


class ConstrainedPlans(LogitsProcessor):
    """Masks every token the plan grammar does not admit; arguments limited to each sample's allowed words."""

    def __init__(self, grammar: PlanGrammar, words: list[frozenset[str]], rows_per_sample: int):
        self.g = grammar
        self.tries = [grammar.args(w) for w in words]
        self.rows_per_sample = rows_per_sample
        self.prompt_len: int | None = None
        self.memo: dict[tuple, tuple] = {}

    def __call__(self, input_ids: torch.LongTensor, scores: torch.FloatTensor) -> torch.FloatTensor:
        if self.prompt_len is None:
            self.prompt_len = input_ids.shape[1]
        mask = torch.full_like(scores, float("-inf"))
        for r, row in enumerate(input_ids[:, self.prompt_len:].tolist()):
            args = self.tries[r // self.rows_per_sample]
            mask[r, self.g.allowed(self._walk(row, args), args)] = 0.0
        return scores + mask

    def _walk(self, row: list[int], args: dict) -> tuple:
        # Keyed by the words' trie too: two samples may share a prefix but not their allowed words.
        key = (id(args),) + tuple(row)
        st = self.memo.get(key)
        if st is None:
            prev = self.g.start() if not row else self._walk(row[:-1], args)
            st = prev if not row else self.g.advance(prev, row[-1], args)
            self.memo[key] = st
        return st


@dataclass
class Generation:
    texts: list[list[str]]          # per sample, num_samples (or 1) plan texts
    seconds: float
    tokens: int = 0
    prompt_tokens: list[int] = field(default_factory=list)


@torch.no_grad()
def generate(m: LoadedModel, prompts: list[tuple[str, ...]], cfg: GenerationConfig,
             words: list[frozenset[str]] | None = None, progress: bool = False) -> Generation:
    """Plans for (goal, context[, steps]) prompts, in input order; batched by prompt length with left padding."""
    if cfg.decoding not in DECODINGS:
        raise ValueError(f"decoding must be one of {DECODINGS}, not {cfg.decoding!r}")
    if cfg.constrained and words is None:
        raise ValueError("constrained decoding needs the allowed argument words of each sample")
    tok, model = m.tokenizer, m.model
    model.eval()
    enc = [encode_sample(tok, p[0], p[1], None, p[2] if len(p) > 2 else "")[0] for p in prompts]
    order = sorted(range(len(enc)), key=lambda i: (len(enc[i]), i))
    # plans returned per prompt: sampling and beam search give num_samples each (beam: the best of its beams)
    n_ret = cfg.num_samples if cfg.decoding in ("sample", "beam") else 1
    beams = max(cfg.num_beams, cfg.num_samples)
    out: list[list[str]] = [[] for _ in prompts]
    grammar = PlanGrammar(tok) if cfg.constrained else None
    torch.manual_seed(cfg.seed)
    t0 = time.perf_counter()
    new_tokens = 0
    for k in tqdm(range(0, len(order), cfg.batch_size), desc="generate", disable=not progress):
        idx = order[k:k + cfg.batch_size]
        n = max(len(enc[i]) for i in idx)
        ids = torch.full((len(idx), n), tok.pad_token_id, dtype=torch.long)
        att = torch.zeros((len(idx), n), dtype=torch.long)
        for r, i in enumerate(idx):
            ids[r, n - len(enc[i]):] = torch.tensor(enc[i])
            att[r, n - len(enc[i]):] = 1
        kw = dict(max_new_tokens=cfg.max_new_tokens, eos_token_id=tok.eos_token_id, pad_token_id=tok.pad_token_id)
        if cfg.decoding == "greedy":
            kw |= dict(do_sample=False, num_beams=1)
        elif cfg.decoding == "sample":
            kw |= dict(do_sample=True, top_k=cfg.top_k, top_p=cfg.top_p, num_return_sequences=n_ret)
        else:
            kw |= dict(do_sample=False, num_beams=beams, num_return_sequences=n_ret)
        rows_per = n_ret if cfg.decoding == "sample" else (beams if cfg.decoding == "beam" else 1)
        if grammar is not None:
            kw["logits_processor"] = LogitsProcessorList([ConstrainedPlans(grammar, [words[i] for i in idx], rows_per)])
        # the model may sit on a GPU (generation actors move it there): inputs go where it is
        gen = model.generate(input_ids=ids.to(model.device), attention_mask=att.to(model.device), **kw)[:, n:]
        for r, seq in enumerate(gen.tolist()):
            i = idx[r // n_ret]
            if tok.eos_token_id in seq:
                seq = seq[:seq.index(tok.eos_token_id)]
            seq = [t for t in seq if t != tok.pad_token_id]
            new_tokens += len(seq)
            out[i].append(tok.decode(seq, skip_special_tokens=True).strip())
    return Generation(out, time.perf_counter() - t0, new_tokens, [len(e) for e in enc])


def generate_for(m: LoadedModel, rows: list[dict], col: str | None, cfg: GenerationConfig,
                 domain: frozenset[str], instructions: str = "goal") -> tuple[list[list[str]], float]:
    """Generations for prepared rows: constrained arguments are the scene's words with context, the domain's without."""
    prompts = [prompt(r, col, instructions) for r in rows]
    words = [scene_words(r) if col else domain for r in rows] if cfg.constrained else None
    g = generate(m, prompts, cfg, words)
    return g.texts, g.seconds
