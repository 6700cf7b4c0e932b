"""roblm's own loop for greedy and sampled plans: one model call per choice, not per token (a row is fed the token
it chose and every token the plan grammar then forces), and finished rows leave the batch."""
from __future__ import annotations

from dataclasses import dataclass

import torch

from roblm.planners.lm.grammar import ArgWords, PlanGrammar

# Finished rows stay in the batch (fed a masked pad) until they are this share of it: dropping them copies the cache.
DROP_SHARE = 0.25


@dataclass
class Constraint:
    """The grammar and, per prompt, what it may name and the step it starts at (constrained decoding)."""

    grammar: PlanGrammar
    args: list[ArgWords]
    starts: list[int]


@dataclass
class Decoded:
    tokens: list[list[int]]           # per row (prompt i's rows are i*n .. i*n+n-1): new tokens, <EOS> included
    logprob: torch.Tensor | None      # per row, sampled with tracking: the log-likelihood of what it drew


def sample_tokens(scores: torch.Tensor, top_k: int, top_p: float) -> torch.Tensor:
    """Top-k then nucleus sampling, one token per row (transformers' warpers' distribution over the k best)."""
    vals, idx = torch.topk(scores, min(top_k, scores.shape[-1]), dim=-1)   # best first
    probs = torch.softmax(vals, dim=-1)                                     # masked tokens: 0
    probs = probs.masked_fill(probs.cumsum(-1) - probs >= top_p, 0.0)       # after the mass reached p
    return idx.gather(-1, torch.multinomial(probs, 1)).squeeze(-1)


@torch.no_grad()
def _grammar_mask(scores: torch.Tensor, rows: list[int], states: list, constraint: Constraint, n: int,
                  eos: int) -> torch.Tensor:
    """`scores` (one line per row of `rows`) with every token the grammar does not allow there masked out."""
    g, ri, ti = constraint.grammar, [], []
    for k, r in enumerate(rows):
        allowed = g.allowed(states[r], constraint.args[r // n]) or [eos]   # nothing to name: the plan ends
        ri.extend([k] * len(allowed))
        ti.extend(allowed)
    mask = torch.full_like(scores, float("-inf"))
    mask[torch.tensor(ri, device=scores.device), torch.tensor(ti, device=scores.device)] = 0.0
    return scores + mask


def _with_forced(g, state, token: int, args, room: int, eos: int) -> tuple[list[int], object]:
    """The chosen token and what the grammar then forces, which joins the same model call (a step's number and
    dot, `(`, `)` or `,`), at most `room` tokens; and the grammar's state after them."""
    new = [token]
    state = g.advance(state, token, args)
    while len(new) < room:
        allowed = g.allowed(state, args)
        if len(allowed) != 1:
            break
        new.append(allowed[0])
        if allowed[0] == eos:
            break
        state = g.advance(state, allowed[0], args)
    return new, state


def _block(feed: dict[int, list[int]], rows: int, pad: int) -> tuple[torch.Tensor, torch.Tensor]:
    """The tokens each row feeds next, right-padded into one block, and the mask of its real ones."""
    width = max(len(v) for v in feed.values())
    block = torch.full((rows, width), pad, dtype=torch.long)
    real = torch.zeros((rows, width), dtype=torch.long)
    for j, toks in feed.items():
        block[j, :len(toks)] = torch.tensor(toks)
        real[j, :len(toks)] = 1
    return block, real


def decode(model, ids: torch.Tensor, att: torch.Tensor, cache, n: int, max_new_tokens: int, eos: int, pad: int,
           sample: tuple[int, float] | None = None, track: bool = False, constraint: Constraint | None = None) -> Decoded:
    """Plans for left-padded prompts `ids` (`att` their mask), `n` rows per prompt; `sample`: (top_k, top_p), else
    greedy; `track`: keep each sampled row's log-likelihood (after the grammar's mask, as ranking reads it);
    `constraint`: constrained decoding."""
    dev = model.device
    ids, att = ids.to(dev), att.to(dev)
    pos = (att.cumsum(-1) - 1).masked_fill(att == 0, 1)   # as transformers numbers left-padded positions
    logits = model(input_ids=ids, attention_mask=att, position_ids=pos, cache=cache, use_cache=True,
                   logits_to_keep=1).logits[:, -1].float()
    if n > 1:   # each prompt's cache computed once for its n rows
        cache.batch_repeat_interleave(n)
        logits, att = logits.repeat_interleave(n, 0), att.repeat_interleave(n, 0)
    rows = att.shape[0]
    nxt = att.sum(-1)                        # per present row: the position its next token takes
    present = list(range(rows))              # the cache's rows, in order
    done = [False] * rows
    out: list[list[int]] = [[] for _ in range(rows)]
    logprob = torch.zeros(rows, dtype=torch.float64) if sample and track else None
    g = constraint.grammar if constraint else None
    states = [g.start(constraint.starts[r // n]) for r in range(rows)] if g else None
    while True:
        live = [j for j, r in enumerate(present) if not done[r]]
        scores = logits[live]
        if g is not None:
            scores = _grammar_mask(scores, [present[j] for j in live], states, constraint, n, eos)
        chosen = sample_tokens(scores, *sample) if sample else scores.argmax(-1)
        if logprob is not None:
            lp = torch.log_softmax(scores, dim=-1).gather(-1, chosen[:, None]).squeeze(-1).double().cpu()
            logprob[[present[j] for j in live]] += lp
        feed: dict[int, list[int]] = {}
        for j, t in zip(live, chosen.tolist()):
            r = present[j]
            new = [t]
            if g is not None and t != eos:
                new, states[r] = _with_forced(g, states[r], t, constraint.args[r // n], max_new_tokens - len(out[r]),
                                              eos)
            new = new[:max_new_tokens - len(out[r])]
            out[r].extend(new)
            if new[-1] == eos or len(out[r]) >= max_new_tokens:
                done[r] = True
            else:
                feed[j] = new
        if not feed:
            break
        if len(present) - len(feed) >= max(1, DROP_SHARE * len(present)):   # the finished rows leave the batch
            keep = sorted(feed)
            cache.batch_select_indices(torch.tensor(keep, device=dev))
            att, nxt, present = att[keep], nxt[keep], [present[j] for j in keep]
            feed = {k: feed[j] for k, j in enumerate(keep)}
        block, real = _block(feed, len(present), pad)
        lengths = real.sum(-1).to(dev)
        att = torch.cat([att, real.to(dev)], dim=1)
        positions = nxt[:, None] + torch.arange(block.shape[1], device=dev)[None, :]
        step = model(input_ids=block.to(dev), attention_mask=att, position_ids=positions, cache=cache,
                     use_cache=True).logits
        # each row's next choice reads the logits after its last real token (a finished row's are unused)
        logits = step[torch.arange(len(present), device=dev), (lengths - 1).clamp(min=0)].float()
        nxt = nxt + lengths
    return Decoded(out, logprob)
