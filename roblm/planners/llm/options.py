"""The `llm` planner's options (no torch, no HTTP: the command lines and EvalConfig import this)."""
from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from urllib.parse import urlsplit, urlunsplit

from roblm.options import OptionError, opt

BACKENDS = ("openai", "hf")
ANSWER_FORMATS = ("text", "json")
SCHEMA_FIELDS = ("json_schema", "json_object")
APIS = ("auto", "completions", "chat")
TEMPLATES = ("roblm", "fewshot")      # or the path of a template file
# Settings that change how answers are fetched, never what they are: left out of the run's hash and of the cache key
OPERATIONAL = ("endpoint", "api_key_env", "concurrency", "request_timeout", "max_retries", "llm_cache",
               "max_answer_bytes", "follow_redirects")


def redact_url(url: str) -> str:
    """A URL as it may be written anywhere: a password in it (`http://user:TOKEN@host`) as `***`."""
    parts = urlsplit(url)
    if parts.password is None:
        return url
    host = parts.netloc.rsplit("@", 1)[1]
    return urlunsplit(parts._replace(netloc=f"{parts.username}:***@{host}"))


def default_cache() -> str:
    return str(Path(os.environ.get("ROBLM_CACHE", Path.home() / ".cache" / "roblm")) / "llm")


@dataclass
class LLMOptions:
    llm_backend: str = opt("openai", "llm: openai (any server with the OpenAI completions or chat-completions API: "
                           "vLLM, TGI, `transformers serve`, hosted APIs) or hf (a local AutoModelForCausalLM in the "
                           "planner actors)", choices=BACKENDS)
    endpoint: str = opt("", "llm, openai: the API's base URL, e.g. http://127.0.0.1:8000/v1")
    llm_model: str = opt("", "llm: the model's name on the server (openai), or a local folder or hub id (hf)")
    llm_api: str = opt("auto", "llm, openai: completions (raw prompt) or chat (messages); auto: completions for "
                       "--prompt-template roblm, chat for fewshot, a template file's own choice", choices=APIS)
    api_key_env: str = opt("", "llm, openai: the environment variable holding the API key (sent as a bearer token; "
                           "never written to rows, configs, logs or the hash)")
    prompt_template: str = opt("roblm", "llm: roblm (the checkpoint's own `Goal [<SEP> Context] <BOS>`), fewshot "
                               "(instructions, the actions, --shots train examples chosen by goal similarity, the "
                               "--context, the goal), or the path of a template file (docs/planners.md)")
    shots: int = opt(3, "llm, fewshot: train examples per prompt, chosen by the similarity of their goal to this goal")
    concurrency: int = opt(4, "llm, openai: requests in flight per planner actor")
    request_timeout: float = opt(60.0, "llm, openai: seconds for a whole answer (connecting, the headers and the "
                                 "whole body, however slowly they come) before the request is retried (connecting: "
                                 "at most 10 s)")
    max_answer_bytes: int = opt(65536, "llm, openai: the most bytes an answer may have; a longer one is not read "
                                "further and its sample is an error row that says so (a plan needs a few KB)")
    follow_redirects: bool = opt(False, "llm, openai: follow a redirect to the same host (scheme and port too); "
                                 "without it, or to another host, a redirect is its sample's error row naming the "
                                 "target (the prompt is never sent on)")
    max_retries: int = opt(4, "llm, openai: retries of a request after a 408, 409, 429, a 5xx, a time-out or a "
                           "refused connection (exponential backoff with jitter; Retry-After waited for in full)")
    llm_cache: str = opt("", "llm: response cache folder, keyed by model, prompt and sampling settings (default: "
                         "$ROBLM_CACHE/llm, else ~/.cache/roblm/llm; `off`: none)")
    temperature: float = opt(1.0, "llm, --decoding sample: the sampling temperature (greedy sends 0)")
    answer_format: str = opt("text", "llm: text (the model writes the plan as it likes; roblm reads it) or json (the "
                             "prompt asks for {\"plan\": [{\"action\", \"arguments\"}]} and the request sends a JSON "
                             "schema of it, the actions and the scene's words as enums, as `response_format`: servers "
                             "that enforce it (vLLM, llama-cpp-python's server) answer only such JSON; with "
                             "--llm-backend hf --constrained the schema is enforced here)", choices=ANSWER_FORMATS)
    schema_field: str = opt("json_schema", "llm, openai, --answer-format json: how the request carries the schema: "
                            "json_schema ({\"type\": \"json_schema\", \"json_schema\": {\"name\", \"strict\", "
                            "\"schema\"}}: OpenAI, vLLM, SGLang) or json_object ({\"type\": \"json_object\", "
                            "\"schema\"}: llama-cpp-python's server, Together)", choices=SCHEMA_FIELDS)

    @property
    def endpoint_url(self) -> str:
        """The endpoint to send requests to, with its credential (never written: `endpoint` is what is)."""
        return getattr(self, "_endpoint_url", self.endpoint)

    def __post_init__(self):
        if self.llm_backend not in BACKENDS:
            raise OptionError(f"--llm-backend {self.llm_backend!r}: one of {', '.join(BACKENDS)}")
        if self.answer_format not in ANSWER_FORMATS:
            raise OptionError(f"--answer-format {self.answer_format!r}: one of {', '.join(ANSWER_FORMATS)}")
        if self.schema_field not in SCHEMA_FIELDS:
            raise OptionError(f"--schema-field {self.schema_field!r}: one of {', '.join(SCHEMA_FIELDS)}")
        if self.answer_format == "json" and self.prompt_template == "roblm":
            raise OptionError("--answer-format json: a RobLM checkpoint's own template asks for the plan grammar, not "
                             "JSON; use --prompt-template fewshot or a template file")
        if self.llm_api not in APIS:
            raise OptionError(f"--llm-api {self.llm_api!r}: one of {', '.join(APIS)}")
        if not self.llm_model:
            raise OptionError("--llm-model: the model to prompt (its name on the server, or a local folder with "
                             "--llm-backend hf)")
        if self.llm_backend == "openai" and not self.endpoint.startswith(("http://", "https://")):
            raise OptionError(f"--endpoint {redact_url(self.endpoint)!r}: the server's base URL, http(s)://host:port/v1")
        # a credential in the URL is kept out of the fields (what configs, summaries and rows are written from)
        if redact_url(self.endpoint) != self.endpoint:
            self._endpoint_url, self.endpoint = self.endpoint, redact_url(self.endpoint)
        if self.api_key_env and self.api_key_env not in os.environ:
            raise OptionError(f"--api-key-env {self.api_key_env}: that environment variable is not set")
        if self.prompt_template not in TEMPLATES and not Path(self.prompt_template).is_file():
            raise OptionError(f"--prompt-template {self.prompt_template!r}: roblm, fewshot, or a template file "
                             f"(not found)")
        for name in ("concurrency", "max_answer_bytes"):
            if getattr(self, name) < 1:
                raise OptionError(f"--{name.replace('_', '-')} {getattr(self, name)}: at least 1")
        for name in ("shots", "max_retries"):
            if getattr(self, name) < 0:
                raise OptionError(f"--{name.replace('_', '-')} {getattr(self, name)}: 0 or more")
        if self.request_timeout <= 0 or self.temperature < 0:
            raise OptionError("--request-timeout: more than 0 seconds; --temperature: 0 or more")
        if self.prompt_template not in TEMPLATES:
            self.prompt_template = str(Path(self.prompt_template).resolve())

    @property
    def cache_dir(self) -> str | None:
        return None if self.llm_cache == "off" else (self.llm_cache or default_cache())
