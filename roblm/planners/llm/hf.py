"""The `llm` planner's in-process backend: any local AutoModelForCausalLM, batched, on the GPU where there is one."""
from __future__ import annotations

import time

from roblm.planners.llm.client import Answer
from roblm.planners.llm.prompts import Prompt
from roblm.planners.llm.structured import complete_steps


class LocalModel:
    """A causal LM loaded once (safetensors only); prompts are answered in batches by length, left-padded."""

    def __init__(self, model: str, batch_size: int = 16, device: str | None = None):
        import torch
        from transformers import AutoModelForCausalLM, AutoTokenizer
        self.torch = torch
        self.tok = AutoTokenizer.from_pretrained(model)
        self.tok.padding_side = "left"
        if self.tok.pad_token_id is None:
            self.tok.pad_token = self.tok.eos_token
        self.model = AutoModelForCausalLM.from_pretrained(model, use_safetensors=True)
        self.device = device or ("cuda" if torch.cuda.is_available() else "cpu")
        self.model.to(self.device).eval()
        self.batch_size = batch_size
        self._grammars: dict = {}
        self._compiler = None

    def grammar(self, spec: dict):
        """A compiled xgrammar grammar for `{"ebnf": ...}` or `{"json_schema": ...}` (cached per spec)."""
        key = tuple(sorted(spec.items()))
        if key not in self._grammars:
            import xgrammar as xgr
            if self._compiler is None:
                info = xgr.TokenizerInfo.from_huggingface(self.tok, vocab_size=self.model.config.vocab_size)
                self._compiler = xgr.GrammarCompiler(info)
            self._grammars[key] = (self._compiler.compile_grammar(spec["ebnf"]) if "ebnf" in spec else
                                   self._compiler.compile_json_schema(spec["json_schema"], any_whitespace=False))
        return self._grammars[key]
    def text(self, p: Prompt) -> str:
        """The prompt as the model reads it: chat messages through its chat template where it has one."""
        if p.api == "chat" and getattr(self.tok, "chat_template", None):
            return self.tok.apply_chat_template([{"role": r, "content": c} for r, c in p.messages], tokenize=False,
                                                add_generation_prompt=True)
        return p.as_text()

    def complete_batch(self, prompts: list[Prompt], sampling: dict) -> list[Answer]:
        """Answers in input order; greedy for temperature 0, else sampled (seeded per call)."""
        torch = self.torch
        encoded = [self.tok(self.text(p), add_special_tokens=False)["input_ids"] for p in prompts]
        cfg = self.model.config
        room = (getattr(cfg, "n_positions", None) or getattr(cfg, "max_position_embeddings", None) or 10 ** 9) - \
            sampling.get("max_tokens", 256)
        # a prompt longer than the model's window keeps its end (the task, and the answer's start)
        encoded = [ids[-room:] if room > 0 and len(ids) > room else ids for ids in encoded]
        order = sorted(range(len(prompts)), key=lambda i: (len(encoded[i]), i))
        out: list[Answer | None] = [None] * len(prompts)
        greedy = not sampling.get("temperature")
        kw = dict(max_new_tokens=sampling.get("max_tokens", 256), do_sample=not greedy,
                  pad_token_id=self.tok.pad_token_id, eos_token_id=self.tok.eos_token_id)
        if not greedy:
            kw |= dict(temperature=sampling["temperature"], top_p=sampling.get("top_p", 1.0), top_k=0)
            torch.manual_seed(int(sampling.get("seed", 0)))
        with torch.no_grad():
            for k in range(0, len(order), self.batch_size):
                idx = order[k:k + self.batch_size]
                t0 = time.perf_counter()
                batch = self.tok.pad({"input_ids": [encoded[i] for i in idx]}, return_tensors="pt")
                n = batch["input_ids"].shape[1]
                extra = {}
                if sampling.get("grammar"):   # constrained: every token the grammar allows, no other
                    import xgrammar.contrib.hf as xhf
                    extra["logits_processor"] = [xhf.LogitsProcessor(self.grammar(sampling["grammar"]))]
                gen = self.model.generate(input_ids=batch["input_ids"].to(self.device),
                                          attention_mask=batch["attention_mask"].to(self.device), **kw, **extra)[:, n:]
                per = (time.perf_counter() - t0) / len(idx)
                for r, i in enumerate(idx):
                    seq = gen[r].tolist()
                    if self.tok.eos_token_id in seq:
                        seq = seq[:seq.index(self.tok.eos_token_id)]
                    seq = [t for t in seq if t != self.tok.pad_token_id]
                    text = self.tok.decode(seq, skip_special_tokens=True)
                    if "ebnf" in (sampling.get("grammar") or {}):
                        text = complete_steps(text)   # cut by max_tokens: back to the last whole step
                    out[i] = Answer(text, len(encoded[i]), len(seq), per)
        return out
