"""The llm planner against real parts: `transformers serve` on a RobLM checkpoint trained here, a fault-injecting
proxy in front of it, the response cache, and the in-process backend."""
from __future__ import annotations

import json
import os
import subprocess
import sys
import threading
import time
from pathlib import Path

import pandas as pd
import pytest

from roblm.eval.config import EvalConfig, OptionError
from roblm.eval.execute import run_local
from tests.conftest import LAYOUTS, SAMPLE, TORCH_THREADS
from roblm.planners.answers import FORMS
from benchmarks.servers import FaultProxy, Served

ROOT = Path(__file__).resolve().parents[2]
KEY = ["split", "trial_id", "annotation", "sample"]
N = 10   # samples per split for the runs through the server


@pytest.fixture(scope="module")
def served_checkpoint(prepared_sample, tmp_path_factory):
    """A tiny RobLM trained long enough on the sample to end its plans (<EOS>): what the server serves."""
    from roblm.planners.lm.train import TrainOptions, train
    out = tmp_path_factory.mktemp("served") / "ckpt"
    train(TrainOptions(str(prepared_sample), str(out), model_config="tiny", vocab_size=500, epochs=30, lr=3e-3,
                       batch_size=8, progress=False, threads=TORCH_THREADS, card_samples=0))
    return out


@pytest.fixture(scope="module")
def server(served_checkpoint, tmp_path_factory):
    s = Served(served_checkpoint, tmp_path_factory.mktemp("serve") / "serve.log")
    s.start()
    yield s
    s.stop()


def llm_cfg(prepared, endpoint, model, cache, max_samples=N, **kw) -> EvalConfig:
    llm = {"endpoint": endpoint, "llm_model": str(model), "llm_cache": str(cache), "concurrency": 2,
           "request_timeout": 30.0, "max_retries": 4} | kw.pop("llm", {})
    return EvalConfig(data=str(prepared), alfred=str(SAMPLE), layouts=str(LAYOUTS), planner="llm", llm=llm,
                      max_samples=max_samples, shard_size=4, max_new_tokens=64, **kw)


def roblm_cfg(prepared, checkpoint, max_samples=N, **kw) -> EvalConfig:
    return EvalConfig(data=str(prepared), alfred=str(SAMPLE), layouts=str(LAYOUTS), planner="roblm",
                      checkpoint=str(checkpoint), max_samples=max_samples, shard_size=4, max_new_tokens=64, **kw)


def rows(info) -> pd.DataFrame:
    return pd.read_parquet(Path(info.out) / "samples").sort_values(KEY).reset_index(drop=True)


@pytest.fixture(scope="module")
def in_process(prepared_sample, served_checkpoint, tmp_path_factory):
    """roblm evaluate's greedy plans of the served checkpoint, in this process (the reference)."""
    return rows(run_local(roblm_cfg(prepared_sample, served_checkpoint), tmp_path_factory.mktemp("ref"), "ref"))


def test_served_greedy_plans_equal_in_process_ones(server, prepared_sample, served_checkpoint, in_process, tmp_path):
    info = run_local(llm_cfg(prepared_sample, server.endpoint, served_checkpoint, tmp_path / "cache"), tmp_path, "s")
    df = rows(info)
    assert len(df) == len(in_process) == 2 * N and df.groupby(KEY).size().max() == 1   # count in = count out
    assert df.error.isna().all()
    same = (df.generated == in_process.generated).mean()
    assert same >= 0.95, same
    # the same plans score and simulate the same
    for c in ("parsed", "full_acc", "success", "n_steps_pred"):
        assert (df[c].astype(str) == in_process[c].astype(str)).mean() >= 0.95, c
    assert set(df.llm_backend) == {"openai"} and set(df.prompt_template) == {"roblm"} and set(df.context) == {"none"}
    assert (df.prompt_tokens > 0).all() and (df.completion_tokens > 0).all() and (df.llm_seconds > 0).all()
    assert (df.llm_cache_hits == 0).all() and (df.llm_retries == 0).all()
    assert set(df.answer_form) <= set(FORMS) and df.completion.notna().all()
    summary = json.loads((Path(info.out) / "summary.json").read_text())
    assert summary["llm"]["request_errors"] == 0 and summary["rows"] == 2 * N


def test_hf_backend_in_process_equals_the_checkpoints_own_greedy(prepared_sample, served_checkpoint, in_process,
                                                                 tmp_path):
    cfg = llm_cfg(prepared_sample, "", served_checkpoint, "off", llm={"llm_backend": "hf"})
    df = rows(run_local(cfg, tmp_path, "hf"))
    assert len(df) == 2 * N and df.error.isna().all() and set(df.llm_backend) == {"hf"}
    assert (df.generated == in_process.generated).mean() >= 0.95


def test_faults_are_retried_with_backoff_and_time_outs_and_the_rows_are_the_same(server, prepared_sample,
                                                                                  served_checkpoint, in_process, tmp_path):
    # requests 0-3: a 429 asking for 1.5 s (Retry-After), a 408, a 500, an answer slower than --request-timeout;
    # then through
    script = {0: ("status", 429, "1.5"), 1: ("status", 408), 2: ("status", 500), 3: ("slow", 4.0)}
    with FaultProxy(server.endpoint, script) as proxy:
        cfg = llm_cfg(prepared_sample, proxy.endpoint, served_checkpoint, "off", max_samples=3,
                      llm={"concurrency": 1, "request_timeout": 2.0})
        t0 = time.perf_counter()
        df = rows(run_local(cfg, tmp_path, "faults"))
        wall = time.perf_counter() - t0
    ref = in_process.merge(df[KEY], on=KEY).sort_values(KEY).reset_index(drop=True)
    assert len(df) == 6 and df.error.isna().all()
    assert list(df.generated) == list(ref.generated)          # the same rows in the end
    assert int(df.llm_retries.sum()) == 4                      # each fault cost one retry, the 408 too
    assert len(proxy.bodies) == 6 + 4
    first = df[df.llm_retries > 0].llm_seconds.max()
    assert first >= 1.5 + 2.0 and wall >= 3.5                  # Retry-After waited for in full, and the time-out


def test_retry_after_is_honoured_in_full_and_read_as_a_date():
    from roblm.planners.llm.client import backoff, retry_after
    assert backoff(0, 45.0) >= 45.0 and backoff(8, None) <= 30.0   # above the backoff cap when the server asks
    assert retry_after("2.5") == 2.5 and retry_after(None) is None and retry_after("soon") is None
    assert retry_after("Wed, 21 Oct 2015 07:28:00 GMT") == 0.0      # a date past: now


def test_answers_no_retry_mends_are_error_rows_and_the_rest_go_on(server, prepared_sample, served_checkpoint,
                                                                  tmp_path):
    script = {0: ("status", 400), 1: ("garbage",)}
    with FaultProxy(server.endpoint, script) as proxy:
        cfg = llm_cfg(prepared_sample, proxy.endpoint, served_checkpoint, "off", max_samples=2,
                      splits=("valid_seen",), llm={"concurrency": 1, "max_retries": 2})
        df = rows(run_local(cfg, tmp_path, "bad"))
    assert len(df) == 2 and len(proxy.bodies) == 2               # neither was retried
    assert set(df.error_kind) == {"LLMRequestError"} and not df.success.any()
    errors = sorted(df.error)
    assert any("HTTP 400" in e for e in errors) and any("not json" in e.lower() or "choices" in e for e in errors)


def test_prompts_file_holds_exactly_what_is_sent_and_the_key_never_leaves(server, prepared_sample, served_checkpoint,
                                                                          tmp_path, monkeypatch):
    out = tmp_path / "prompts.jsonl"
    r = subprocess.run([sys.executable, "-m", "roblm.cli", "prompts", "--data", str(prepared_sample), "--splits",
                        "valid_seen", "--prompt-template", "fewshot", "--shots", "3", "--context", "scene_graph",
                        "--max-samples", "3", "--out", str(out)], capture_output=True, text=True, cwd=ROOT)
    assert r.returncode == 0, r.stderr
    lines = [json.loads(ln) for ln in out.read_text().splitlines()]
    assert len(lines) == 3 and all(ln["api"] == "chat" and ln["messages"] for ln in lines)
    assert json.loads(r.stdout)["prompts"] == 3
    monkeypatch.setenv("ROBLM_TEST_API_KEY", "sk-secret-0123456789")
    with FaultProxy(server.endpoint, {}) as proxy:
        cfg = llm_cfg(prepared_sample, proxy.endpoint, served_checkpoint, "off", max_samples=3, splits=("valid_seen",),
                      context="scene_graph", llm={"prompt_template": "fewshot", "shots": 3, "concurrency": 1,
                                                  "api_key_env": "ROBLM_TEST_API_KEY"})
        info = run_local(cfg, tmp_path, "fewshot")
    sent = sorted(json.dumps(b["messages"]) for b in proxy.bodies)
    assert sent == sorted(json.dumps(ln["messages"]) for ln in lines)
    assert set(proxy.auth) == {"Bearer sk-secret-0123456789"}
    df = rows(info)
    assert len(df) == 3 and set(df.shots) == {3} and set(df.prompt_template) == {"fewshot"}
    for f in Path(info.out).rglob("*"):
        if f.is_file():
            assert b"sk-secret" not in f.read_bytes(), f


def test_fewshot_examples_are_never_from_the_evaluated_split(prepared_sample, served_checkpoint):
    with pytest.raises(OptionError, match="train split"):
        llm_cfg(prepared_sample, "http://127.0.0.1:9/v1", served_checkpoint, "off", splits=("train",),
                llm={"prompt_template": "fewshot", "shots": 3})
    from roblm.planners.llm.prompts import PromptBuilder
    cfg = llm_cfg(prepared_sample, "http://127.0.0.1:9/v1", served_checkpoint, "off",
                  llm={"prompt_template": "fewshot", "shots": 3})
    b = PromptBuilder(cfg, "fewshot", 3, "auto")
    row = pd.read_parquet(prepared_sample / "valid_seen.parquet").iloc[0].to_dict()
    shots = b.examples.nearest(row["goal"], 3)
    train = set(pd.read_parquet(prepared_sample / "train.parquet").trial_id)
    assert len(shots) == 3 and all(s["trial_id"] in train for s in shots)
    assert len({s["trial_id"] for s in shots}) == 3                # one example per trajectory
    assert b.build(row) == b.build(row)                            # deterministic


def test_the_server_stopped_mid_run_leaves_error_rows_that_retry_errors_fills_and_the_cache_answers_alone(
        server, prepared_sample, served_checkpoint, in_process, tmp_path):
    cache = tmp_path / "cache"
    cfg = llm_cfg(prepared_sample, server.endpoint, served_checkpoint, cache, llm={"max_retries": 1})
    stopped = []

    def stopper():   # the server dies once a few answers are in
        deadline = time.time() + 300
        while time.time() < deadline and not stopped:
            if cache.is_dir() and len(list(cache.rglob("*.json"))) >= 6:
                server.stop()
                stopped.append(time.time())
            time.sleep(0.02)
    t = threading.Thread(target=stopper)
    t.start()
    first = rows(run_local(cfg, tmp_path, "down"))
    t.join()
    assert stopped, "the server was never stopped"
    errors = first[first.error.notna()]
    assert len(first) == 2 * N and 0 < len(errors) < 2 * N      # count in = count out, some could not be answered
    assert set(errors.error_kind) == {"LLMRequestError"} and errors.error.str.contains("cannot connect").all()
    cached = len(list(cache.rglob("*.json")))

    server.start()
    info = run_local(cfg, tmp_path, "down", resume=True, retry=True)
    again = rows(info)
    assert info.retried == len(errors)                          # exactly the error rows ran again
    assert len(list(cache.rglob("*.json"))) - cached == len(errors)   # and only they were asked for
    assert len(again) == 2 * N and again.error.isna().all() and again.groupby(KEY).size().max() == 1
    assert (again.generated == in_process.generated).mean() >= 0.95
    kept = first[first.error.isna()].merge(again, on=KEY, suffixes=("", "_again"))
    assert (kept.shard_seconds == kept.shard_seconds_again).all()   # the rows that were fine are kept as written

    server.stop()   # gone: another reach over the same prompts is answered from the cache alone
    other = rows(run_local(llm_cfg(prepared_sample, server.endpoint, served_checkpoint, cache, reach="location"),
                           tmp_path, "cached"))
    assert len(other) == 2 * N and other.error.isna().all() and (other.llm_cache_hits == 1).all()
    assert list(other.generated) == list(again.generated) and set(other.reach) == {"location"}
    server.start()   # for any test after this one


def test_feasible_selection_and_replanning_work_through_the_server(server, prepared_sample, served_checkpoint,
                                                                   tmp_path):
    """Sampled candidates (seeded per candidate: the same plans again), the first executable one chosen; and
    replanning after a failed step (the model continues after the steps carried out)."""
    sampled = dict(decoding="sample", num_samples=3, select="feasible", splits=("valid_seen",))
    a = rows(run_local(llm_cfg(prepared_sample, server.endpoint, served_checkpoint, tmp_path / "c1", max_samples=4,
                               **sampled), tmp_path, "feasible"))
    assert len(a) == 4 and a.error.isna().all() and (a.candidates == 3).all() and a.chosen_rank.notna().all()
    assert (a.llm_cache_hits == 0).all() and a.completion.notna().all()
    b = rows(run_local(llm_cfg(prepared_sample, server.endpoint, served_checkpoint, tmp_path / "c2", max_samples=4,
                               **sampled), tmp_path, "feasible-again"))
    assert list(b.generated) == list(a.generated)                 # the seeds make sampling reproducible
    r = rows(run_local(llm_cfg(prepared_sample, server.endpoint, served_checkpoint, tmp_path / "c3", max_samples=8,
                               splits=("valid_seen",), replan=1), tmp_path, "replan"))
    assert len(r) == 8 and r.error.isna().all() and r.n_replans.notna().all()
    replanned = r[r.n_replans > 0]
    assert len(replanned) > 0            # something was replanned: the assertions below are not vacuous
    from roblm.dataset.plan import parse_plan
    for rp, first, final in zip(replanned.replans, replanned.initial_plan, replanned.generated):
        assert rp[0]["plan"] == final
        kept = parse_plan(first).plan.steps[:rp[0]["step"]]     # the steps carried out before the failed one
        assert parse_plan(final).plan.steps[:len(kept)] == kept


def test_a_model_retrained_into_the_same_folder_misses_the_cache(prepared_sample, tiny_checkpoint, tmp_path):
    """The openai backend's answers are keyed by a local model folder's content, as the run's hash is (before issue
    35's fix, by its path: a model retrained into the folder was served the old weights' answers)."""
    import shutil
    from safetensors.torch import load_file, save_file
    from roblm.planners.llm.client import Answer, LLMRequestError
    from roblm.planners.llm.planner import LLMPlanner
    folder = tmp_path / "model"
    shutil.copytree(tiny_checkpoint, folder)
    # nothing listens there, and no retry: only the cache can answer
    cfg = llm_cfg(prepared_sample, "http://127.0.0.1:9/v1", folder, tmp_path / "cache", max_samples=1,
                  llm={"max_retries": 0, "request_timeout": 2.0})
    first = LLMPlanner(cfg)
    row = pd.read_parquet(prepared_sample / "valid_seen.parquet").iloc[0].to_dict()
    item = (first.prompts.build(row), first.sampling(0, row))
    first.models.cache.put(cache_key_of(first.models, item), Answer("0.GotoLocation(countertop)"))
    assert isinstance(LLMPlanner(cfg).fetch([item])[0], Answer)            # the same weights: cached
    w = load_file(folder / "model.safetensors")
    save_file({k: v + 0.01 for k, v in w.items()}, folder / "model.safetensors", metadata={"format": "pt"})
    assert isinstance(LLMPlanner(cfg).fetch([item])[0], LLMRequestError)   # retrained: asked again


def cache_key_of(models, item):
    from roblm.planners.llm.client import cache_key
    return cache_key(models.model_id, *item)


def test_an_llm_agent_plays_episodes_through_jobs_eval_on_ray_and_retry_errors_fills_a_stopped_server(
        server, prepared_sample, served_checkpoint, tmp_path):
    """--loop step --planner llm behind `transformers serve`, through jobs/eval.py on a local Ray head: one row per
    episode with its trace; the server stopped mid-run leaves error rows, which --resume --retry-errors fills."""
    cache, out = tmp_path / "cache", tmp_path / "runs"
    rules = tmp_path / "rules.txt"   # short instructions: the tiny model's context is 768 tokens
    rules.write_text("Act. think: first, then the step.\n")
    args = [sys.executable, str(ROOT / "jobs" / "eval.py"), "--data", str(prepared_sample), "--alfred", str(SAMPLE),
            "--layouts", str(LAYOUTS), "--planner", "llm", "--loop", "step", "--max-steps", "4", "--agent-template",
            str(rules), "--endpoint", server.endpoint, "--llm-model", str(served_checkpoint), "--llm-api", "completions",
            "--llm-cache", str(cache), "--max-retries", "1", "--request-timeout", "30", "--max-new-tokens", "24",
            "--max-samples", "6", "--shard-size", "2", "--ray-num-cpus", "2", "--out", str(out), "--run-id", "agent",
            "--max-in-flight", "1", "--agent-turns", "1",
            "--max-error-rate", "1", "--no-progress"]
    env = {k: v for k, v in os.environ.items() if k != "RAY_ADDRESS"}
    stopped = []

    def stopper():   # the server dies once a shard's episodes are written
        deadline = time.time() + 300
        while time.time() < deadline and not stopped:
            if any((out / "agent" / "samples").glob("*.parquet")):
                server.stop()
                stopped.append(time.time())
            time.sleep(0.02)
    t = threading.Thread(target=stopper)
    t.start()
    r = subprocess.run(args, capture_output=True, text=True, timeout=600, env=env)
    t.join()
    assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-3000:]
    assert stopped, "the server was never stopped"
    first = pd.read_parquet(out / "agent" / "samples")
    errors = first[first.error.notna()]
    assert len(first) == 12 and 0 < len(errors) < 12 and first.groupby(KEY).size().max() == 1
    assert set(errors.error_kind) == {"LLMRequestError"} and (errors.stop_reason == "error").all()
    server.start()
    r = subprocess.run(args + ["--resume", "--retry-errors"], capture_output=True, text=True, timeout=600, env=env)
    assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-3000:]
    again = pd.read_parquet(out / "agent" / "samples")
    assert len(again) == 12 and again.error.isna().all() and again.groupby(KEY).size().max() == 1
    assert set(again.stop_reason) <= {"goal", "done", "max_steps"} and (again.steps >= 1).all()
    for row in again.itertuples():
        assert len(row.trace) == row.steps and all(t["observation"] for t in row.trace)
    assert again.completion_tokens.notna().all() and set(again.llm_backend) == {"openai"}
    assert set(again.prompt_template) == {"rules.txt"}
    # an episode played again from its start: the turns answered before the server stopped come from the cache
    replayed = errors[["split", "trial_id", "annotation", "sample", "steps"]].merge(again, on=KEY,
                                                                                 suffixes=("_first", ""))
    assert (replayed.llm_cache_hits >= replayed.steps_first).all()
    kept = first[first.error.isna()].merge(again, on=KEY, suffixes=("", "_again"))
    assert (kept.shard_seconds == kept.shard_seconds_again).all()   # the rows that were fine are kept as written
