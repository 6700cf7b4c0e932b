"""The `llm` planner: a prompted language model behind an OpenAI-compatible server or in this process; its
answers mapped onto the plan grammar, fetched concurrently, retried, and cached."""
from __future__ import annotations

import importlib.util
import json
from pathlib import Path

from roblm import storage
from roblm.dataset.plan import parse_plan
from roblm.dataset.samples import splits_domain
from roblm.planners.base import Planned, Planner
from roblm.planners.answers import Vocabulary, answer_counts, map_answer, mapped_plans
from roblm.planners.llm.client import Answer, LLMRequestError
from roblm.planners.llm.models import Models
from roblm.planners.llm.options import TEMPLATES, LLMOptions
from roblm.planners.llm.prompts import PromptBuilder, continued, read_template
from roblm.planners.llm.structured import plan_ebnf, plan_schema, response_format


class LLMPlanner(Planner):
    """Per sample, one prompt per candidate (greedy: temperature 0; sampled: candidate k seeded seed + k)."""

    name = "llm"

    @classmethod
    def check(cls, cfg) -> None:
        o = cfg.llm if cfg.llm is not None else LLMOptions()   # (no --llm-model: LLMOptions says so)
        if cfg.decoding == "beam":
            raise ValueError("--planner llm: --decoding greedy or sample")
        if cfg.constrained and o.llm_backend != "hf":
            raise ValueError("--planner llm --constrained: decodes with the plan grammar in this process, so it needs "
                             "--llm-backend hf; a server is held to the plan by --answer-format json instead")
        if cfg.constrained and importlib.util.find_spec("xgrammar") is None:
            raise ValueError("--llm-backend hf --constrained needs xgrammar (pip install --no-deps xgrammar "
                             "apache-tvm-ffi; `make install` does)")
        if o.prompt_template != "roblm" and o.shots:
            if "train" in cfg.splits:
                raise ValueError(f"--shots {o.shots}: the examples come from the train split, which this run "
                                 f"evaluates; evaluate other splits, or --shots 0")
            if not storage.is_file(storage.join(cfg.data, "train.parquet")):
                raise ValueError(f"--shots {o.shots}: {cfg.data}/train.parquet (the examples' split) not found")
        if o.prompt_template not in TEMPLATES:
            read_template(o.prompt_template)
        if o.llm_backend == "hf" and Path(o.llm_model).exists() and not (Path(o.llm_model) / "config.json").is_file():
            raise ValueError(f"--llm-model {o.llm_model}: no config.json (a transformers model folder is expected)")

    def __init__(self, cfg, world=None):
        super().__init__(cfg, world)
        self.o = o = cfg.llm
        self.prompts = PromptBuilder(cfg, o.prompt_template, o.shots, o.llm_api, o.answer_format)
        self.models = Models(o, cfg.batch_size)
        self.domain = splits_domain(cfg.data, cfg.splits)
        self.template = o.prompt_template if o.prompt_template in TEMPLATES else Path(o.prompt_template).name

    def sampling(self, k: int, row: dict) -> dict:
        """The request's sampling settings for candidate k, and what holds the answer to the plan's form: the JSON
        schema a server is asked for, or the grammar this process decodes with (all part of the cache key)."""
        cfg, o = self.cfg, self.o
        if cfg.decoding == "greedy" or (cfg.greedy_first and k == 0):
            out = {"temperature": 0.0, "max_tokens": cfg.max_new_tokens}
        else:
            out = {"temperature": o.temperature, "top_p": cfg.top_p, "max_tokens": cfg.max_new_tokens,
                   "seed": cfg.seed + k}
        v = self.vocab(row)
        words = v.scene or v.domain
        if o.llm_backend == "openai" and o.answer_format == "json":
            out["response_format"] = response_format(words, o.schema_field)
        elif cfg.constrained:
            out["grammar"] = ({"json_schema": json.dumps(plan_schema(words), sort_keys=True)}
                              if o.answer_format == "json" else {"ebnf": plan_ebnf(words)})
        return out

    def plan(self, rows: list[dict]) -> list[Planned]:
        return self._planned(rows, range(1 if self.cfg.greedy_first else self.cfg.num_samples))

    def more_candidates(self, rows: list[dict]) -> list[Planned]:
        return self._planned(rows, range(1, self.cfg.num_samples))

    def continue_plans(self, rows: list[dict], prefixes: list[str], bans: list) -> tuple[list[str], float]:
        """Per row, the steps carried out and the model's rest of the plan (with the roblm template the failed step
        cannot be banned on a server: the model continues greedily after the steps carried out)."""
        prompts = [self.prompts.build(r, p, b) for r, p, b in zip(rows, prefixes, bans)]
        got = self.fetch([(p, self.sampling(0, r)) for p, r in zip(prompts, rows)])
        bad = [a for a in got if isinstance(a, LLMRequestError)]
        if bad:
            raise bad[0]
        out = []
        for r, prefix, a in zip(rows, prefixes, got):
            vocab = self.vocab(r)
            if self.o.prompt_template == "roblm":
                out.append(map_answer(f"{prefix} {a.text}".strip(), vocab).text)
            else:
                m = map_answer(a.text, vocab)
                out.append(continued(prefix, parse_plan(m.text).plan if m.form != "unmapped" else None, a.text))
        return out, sum(a.seconds for a in got)

    def vocab(self, row: dict) -> Vocabulary:
        return Vocabulary.for_row(self.domain, row)

    def fetch(self, items: list) -> list:
        return self.models.fetch(items)

    def _planned(self, rows: list[dict], ks: range) -> list[Planned]:
        ks = list(ks)
        prompts = [self.prompts.build(r) for r in rows]
        got = self.fetch([(p, self.sampling(k, r)) for p, r in zip(prompts, rows) for k in ks])
        out = []
        for i, r in enumerate(rows):
            answers = got[i * len(ks):(i + 1) * len(ks)]
            ok = [a for a in answers if isinstance(a, Answer)]
            fields = {"llm_backend": self.o.llm_backend, "llm_model": self.o.llm_model,
                      "prompt_template": self.template, "shots": 0 if self.o.prompt_template == "roblm" else self.o.shots,
                      "prompt_tokens": _total(a.prompt_tokens for a in ok),
                      "completion_tokens": _total(a.completion_tokens for a in ok),
                      "llm_seconds": sum(a.seconds for a in answers), "llm_retries": sum(a.retries for a in answers),
                      "llm_cache_hits": sum(a.cached for a in ok)}
            failed = [a for a in answers if isinstance(a, LLMRequestError)]
            if failed:   # the sample is an error row (resumed with --retry-errors once the server answers)
                out.append(Planned([], fields=fields | {"error": f"llm {self.o.endpoint or self.o.llm_model}: "
                                                                 f"{failed[0]}", "error_kind": "LLMRequestError",
                                                        "success": False}))
                continue
            texts, per_text = mapped_plans([a.text for a in ok], self.vocab(r))
            seconds = sum(a.seconds for a in ok) / len(ok)
            out.append(Planned(texts, seconds, fields=fields | {"per_text": per_text}))
        return out

    summary_columns = ("answer_form", "answer_errors", "prompt_tokens", "completion_tokens", "llm_retries", "llm_cache_hits",
                       "llm_backend")

    @staticmethod
    def summarize(df, cfg=None) -> dict:
        """Answer forms, tokens, retries, cache hits and request errors of a run's rows."""
        if "llm_backend" not in df or df.empty:
            return {}
        n = len(df)
        num = lambda c: float(df[c].dropna().astype(float).sum()) if c in df else 0.0
        return {"llm": {**answer_counts(df), "prompt_tokens_mean": round(num("prompt_tokens") / n, 1),
                        "completion_tokens_mean": round(num("completion_tokens") / n, 1),
                        "retries": int(num("llm_retries")), "cache_hits": int(num("llm_cache_hits")),
                        "request_errors": int((df.error_kind == "LLMRequestError").sum())}}


def _total(values) -> int | None:
    vals = [v for v in values if v is not None]
    return sum(vals) if vals else None


