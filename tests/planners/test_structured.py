"""Answers held to the plan's form: `--answer-format json` against a real server that enforces a JSON schema
(llama-cpp-python's OpenAI-compatible server on a RobLM checkpoint written as GGUF), and `--llm-backend hf
--constrained` (xgrammar) on both validation splits of the sample."""
from __future__ import annotations

import json
from pathlib import Path

import pandas as pd
import pytest

from roblm.alfred.trajectories import HIGH_ACTIONS
from roblm.dataset.plan import ARITY, parse_plan
from roblm.dataset.samples import scene_words
from roblm.eval.config import EvalConfig
from roblm.eval.execute import run_local
from roblm.planners.llm.structured import plan_ebnf, plan_schema, response_format
from tests.conftest import LAYOUTS, SAMPLE

KEY = ["split", "trial_id", "annotation", "sample"]


def cfg(prepared, llm: dict, **kw) -> EvalConfig:
    return EvalConfig(data=str(prepared), alfred=str(SAMPLE), layouts=str(LAYOUTS), planner="llm",
                      llm={"llm_cache": "off", "prompt_template": "fewshot", "shots": 0} | llm, shard_size=16, **kw)


def rows(info) -> pd.DataFrame:
    return pd.read_parquet(Path(info.out) / "samples").sort_values(KEY).reset_index(drop=True)


def test_the_schema_names_only_the_actions_and_the_scenes_words():
    words = {"apple", "fridge"}
    s = plan_schema(words)
    steps = s["properties"]["plan"]["items"]["anyOf"]
    assert {st["properties"]["action"]["const"] for st in steps} == set(HIGH_ACTIONS)
    assert all(st["properties"]["arguments"]["items"]["enum"] == ["apple", "fridge"] for st in steps)
    assert {st["properties"]["action"]["const"]: st["properties"]["arguments"]["maxItems"] for st in steps} == ARITY
    assert response_format(words)["json_schema"]["schema"] == s
    assert response_format(words, "json_object") == {"type": "json_object", "schema": s}
    assert '"fridge"' in plan_ebnf(words) and '"19." step' in plan_ebnf(words)


@pytest.fixture(scope="module")
def untrained(tiny_checkpoint, tmp_path_factory):
    """A GPT-2 of random weights with the checkpoint's tokenizer: a local model that knows no plan at all."""
    from transformers import AutoTokenizer
    from roblm.planners.lm.model import build_model
    tok = AutoTokenizer.from_pretrained(tiny_checkpoint)
    out = tmp_path_factory.mktemp("untrained")
    build_model("tiny", tok, n_positions=2048, seed=1).save_pretrained(out)
    tok.save_pretrained(out)
    return out


def test_hf_constrained_gives_only_parseable_plans_on_both_validation_splits(prepared_sample, untrained, tmp_path):
    """The same local model and prompts, with and without the grammar: unconstrained, a model of random weights
    writes nothing that parses; constrained, every answer parses and names only its scene's words."""
    llm = {"llm_backend": "hf", "llm_model": str(untrained)}
    free = rows(run_local(cfg(prepared_sample, llm, max_new_tokens=96), tmp_path, "free"))
    held = rows(run_local(cfg(prepared_sample, llm, max_new_tokens=96, constrained=True), tmp_path, "held"))
    assert len(held) == len(free) == 84 and set(held.split) == {"valid_seen", "valid_unseen"}
    assert held.error.isna().all() and held.parsed.all() and held.args_in_scene.all()
    assert (held.answer_form == "plan").all()
    assert free.parsed.mean() < 0.1, free.parsed.mean()     # the grammar, not the model, makes them parse
    data = pd.concat([pd.read_parquet(prepared_sample / f"{s}.parquet") for s in ("valid_seen", "valid_unseen")])
    words = {(r.trial_id, r.annotation): scene_words(r._asdict()) for r in data.itertuples()}
    for r in held.itertuples():
        assert {a for st in parse_plan(r.parsed_plan).plan.steps for a in st.args} <= words[(r.trial_id, r.annotation)]


def test_hf_constrained_json_reads_back_as_json(prepared_sample, tiny_checkpoint, tmp_path):
    llm = {"llm_backend": "hf", "llm_model": str(tiny_checkpoint), "answer_format": "json"}
    df = rows(run_local(cfg(prepared_sample, llm, max_new_tokens=160, constrained=True, max_samples=4), tmp_path, "j"))
    assert len(df) == 8 and df.parsed.all() and (df.answer_form == "json").all()
    for r in df.itertuples():
        plan = whole(r.completion, r.completion_tokens, 160)
        assert plan is None or {s["action"] for s in plan} <= set(HIGH_ACTIONS)


def whole(text: str, tokens, limit: int):
    """The answer's JSON plan, or None where the token limit cut it off (its whole steps were read)."""
    try:
        return json.loads(text)["plan"]
    except ValueError:
        assert tokens >= limit - 1, text       # JSON that is not cut off always parses
        return None


@pytest.fixture(scope="module")
def llama_server(untrained, tmp_path_factory):
    pytest.importorskip("llama_cpp.server", reason="llama-cpp-python[server] is not installed (pip install "
                                                  "'.[test]' builds it)")
    from benchmarks.servers import LlamaServed, write_gguf
    d = tmp_path_factory.mktemp("llama")
    s = LlamaServed(write_gguf(untrained, d / "roblm.gguf"), d / "server.log")
    s.start()
    yield s
    s.stop()


def test_answer_format_json_against_a_server_that_enforces_the_schema(llama_server, prepared_sample, tmp_path):
    """llama-cpp-python's server decodes under the request's schema: every answer of a model of random weights is
    JSON of the schema, with the sample's scene words, and reads back as a plan; the same server asked for text
    answers what the model likes."""
    llm = {"endpoint": llama_server.endpoint, "llm_model": "roblm", "answer_format": "json",
           "schema_field": "json_object", "concurrency": 2}
    df = rows(run_local(cfg(prepared_sample, llm, max_new_tokens=1200, max_samples=6), tmp_path, "json"))
    assert len(df) == 12 and df.error.isna().all() and (df.answer_form == "json").all() and df.parsed.all()
    data = pd.concat([pd.read_parquet(prepared_sample / f"{s}.parquet") for s in ("valid_seen", "valid_unseen")])
    words = {(r.trial_id, r.annotation): scene_words(r._asdict()) for r in data.itertuples()}
    for r in df.itertuples():
        plan = json.loads(r.completion)["plan"]       # never cut off: the schema ends it within 20 steps
        assert all(s["action"] in HIGH_ACTIONS and len(s["arguments"]) == ARITY[s["action"]] and
                   set(s["arguments"]) <= words[(r.trial_id, r.annotation)] for s in plan)
    text = rows(run_local(cfg(prepared_sample, {**llm, "answer_format": "text"}, max_new_tokens=60, max_samples=6),
                          tmp_path, "text"))
    assert not text.completion.str.lstrip().str.startswith("{").all()
