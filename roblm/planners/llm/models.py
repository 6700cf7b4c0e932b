"""A model's answers for a batch of prompts: from the cache, else from an OpenAI-compatible server (concurrent
requests) or a local transformers model (batched): what the llm planner and the llm agent share."""
from __future__ import annotations

import os
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

from roblm.digest import content_digest
from roblm.errors import UserError
from roblm.planners.llm.client import Answer, LLMRequestError, OpenAIClient, ResponseCache, cache_key


def model_identity(model: str) -> str:
    """A local model folder by its content (weights and tokenizer: roblm.digest, streamed and cached, the same
    digest the run's hash has), a hub id or a server's model name by its name."""
    if not Path(model).is_dir():
        return model
    return content_digest(model, ("*.safetensors", "tokenizer*.json"))


class Models:
    """The `--llm-*` options' model, asked for answers."""

    def __init__(self, o, batch_size: int):
        self.o = o
        self.cache = ResponseCache(o.cache_dir)
        self.local = self.client = None
        if o.llm_backend == "openai":
            key = os.environ.get(o.api_key_env) if o.api_key_env else None
            if o.api_key_env and key is None:
                import platform
                raise UserError(f"--api-key-env {o.api_key_env}: not set on {platform.node()}, where this planner "
                                f"runs (set it on every node, or in the job's runtime_env env_vars)")
            self.client = OpenAIClient(o.endpoint_url, o.llm_model, key, o.request_timeout, o.max_retries,
                                       o.max_answer_bytes, o.follow_redirects)
            self.pool = ThreadPoolExecutor(o.concurrency, thread_name_prefix="llm-request")
            # a server's model named by a local folder (`transformers serve <folder>`): its answers are keyed by
            # the folder's content, as the run's hash is, so a model retrained into the folder misses the cache
            self.model_id = o.llm_model if not Path(o.llm_model).is_dir() else \
                f"{o.llm_model}@{model_identity(o.llm_model)}"
        else:
            from roblm.planners.llm.hf import LocalModel
            self.local = LocalModel(o.llm_model, batch_size)
            self.model_id = f"hf:{model_identity(o.llm_model)}"

    def fetch(self, items: list) -> list:
        """An Answer (or the LLMRequestError that ended it) per (prompt, sampling), in order; the cache first."""
        keys = [cache_key(self.model_id, p, s) for p, s in items]
        out: list = [self.cache.get(k) for k in keys]
        todo = [i for i, a in enumerate(out) if a is None]
        if self.client is not None:
            def one(i):
                try:
                    return self.client.complete(*items[i])
                except LLMRequestError as e:
                    return e
            fetched = list(self.pool.map(one, todo))
        else:
            groups: dict = {}
            for i in todo:   # a batch per sampling setting (a candidate's seed)
                groups.setdefault(repr(sorted(items[i][1].items())), []).append(i)
            got = {}
            for idx in groups.values():
                for i, a in zip(idx, self.local.complete_batch([items[i][0] for i in idx], items[idx[0]][1])):
                    got[i] = a
            fetched = [got[i] for i in todo]
        for i, a in zip(todo, fetched):
            out[i] = a
            if isinstance(a, Answer):
                self.cache.put(keys[i], a)
        return out
