"""Tokenizer, model, training (resume), generation and constrained decoding on the sample, offline."""
import json

import pandas as pd
import pytest
import torch
from safetensors.torch import load_file

from roblm.planners.lm.generate import GenerationConfig, generate
from roblm.planners.lm.grammar import PlanGrammar
from roblm.planners.lm.model import SYMBOLS, encode_sample, load_checkpoint, train_tokenizer
from roblm.dataset.plan import parse_plan
from roblm.planners.lm.train import TrainOptions, train
from tests.conftest import TORCH_THREADS


@pytest.fixture(scope="session")
def prepared(prepared_sample):
    return prepared_sample


@pytest.fixture(scope="session")
def checkpoint(prepared, tmp_path_factory):
    out = tmp_path_factory.mktemp("ckpt") / "tiny"
    rec = train(TrainOptions(str(prepared), str(out), context="scene_graph", symbols=True, model_config="tiny",
                             vocab_size=600, epochs=6, lr=3e-3, batch_size=8, progress=False, threads=TORCH_THREADS))
    return out, rec


def test_tokenizer_isolates_plan_syntax(prepared):
    df = pd.read_parquet(prepared / "train.parquet")
    tok = train_tokenizer(df.goal.tolist() + df.plan.tolist(), vocab_size=500, symbol_tokens=True)
    for plan in df.plan:
        ids = tok.encode(plan, add_special_tokens=False)
        pieces = []
        for k, step in enumerate(plan.split(" ")):
            pieces += ([] if k == 0 else tok.encode(" ", add_special_tokens=False)) + tok.encode(step, add_special_tokens=False)
        assert ids == pieces
    assert len(SYMBOLS) == 64 and len(set(SYMBOLS)) == 64
    assert tok.convert_ids_to_tokens(tok.encode("- fnk sink", add_special_tokens=False))[1].strip("Ġ ") == "fnk"
    ids, n = encode_sample(tok, "wash it", "ctx", "0.GotoLocation(sink)")
    assert ids[n - 1] == tok.bos_token_id and ids[-1] == tok.eos_token_id and tok.sep_token_id in ids[:n]


def test_training_record_and_checkpoint(checkpoint):
    out, rec = checkpoint
    assert rec["steps_done"] == rec["total_steps"] and len(rec["history"]) == 6
    assert rec["history"][-1]["valid_seen_loss"] < rec["history"][0]["valid_seen_loss"]
    m, training = load_checkpoint(out)
    assert training["context_column"] == "context_scene_graph_symbols"
    weights = load_file(str(out / "model.safetensors"))
    assert torch.equal(m.model.state_dict()["transformer.wte.weight"], weights["transformer.wte.weight"])


def test_resume_equals_uninterrupted(prepared, tmp_path):
    common = dict(model_config="tiny", vocab_size=400, epochs=2, batch_size=16, progress=False, seed=3,
                  max_train_samples=48)
    train(TrainOptions(str(prepared), str(tmp_path / "a"), **common))
    train(TrainOptions(str(prepared), str(tmp_path / "b"), max_steps=4, **common))   # "killed" after 4 steps
    rec = train(TrainOptions(str(prepared), str(tmp_path / "b"), **common))        # resumed
    assert rec["steps_done"] == 6
    a, b = load_file(str(tmp_path / "a" / "model.safetensors")), load_file(str(tmp_path / "b" / "model.safetensors"))
    assert all(torch.allclose(a[k], b[k], atol=1e-6) for k in a)


def test_the_progress_counts_to_the_steps_this_call_makes(prepared, tmp_path):
    """--max-steps stops before the schedule's end: the progress counts to it, not to the schedule's length."""
    import logging
    from roblm.progress import log
    seen: list[str] = []
    handler = logging.Handler(logging.INFO)
    handler.emit = lambda record: seen.append(record.getMessage())
    level = log.level
    log.addHandler(handler)   # (on roblm's logger itself: an earlier test may have stopped it propagating)
    log.setLevel(logging.INFO)
    try:
        rec = train(TrainOptions(str(prepared), str(tmp_path / "m"), model_config="tiny", vocab_size=400, epochs=2,
                                 batch_size=16, seed=3, max_train_samples=48, max_steps=4))
    finally:
        log.removeHandler(handler)
        log.setLevel(level)
    assert rec["total_steps"] == 6 and rec["steps_done"] == 4
    assert any(m.startswith("train: 4/4 done") for m in seen), seen


def test_checkpoint_is_what_the_hf_ecosystem_expects(checkpoint):
    """Auto classes load it; generation_config.json decodes greedily to <EOS>; a model card; no optimizer inside."""
    from transformers import AutoModelForCausalLM, AutoTokenizer, GenerationConfig as HFGeneration
    out = checkpoint[0]
    model = AutoModelForCausalLM.from_pretrained(out, use_safetensors=True)
    tok = AutoTokenizer.from_pretrained(out)
    gen = HFGeneration.from_pretrained(out)
    assert gen.eos_token_id == tok.eos_token_id and gen.do_sample is False and gen.num_beams == 1
    card = (out / "README.md").read_text()
    assert "library_name: transformers" in card and "scene_graph" in card and "valid_seen loss" in card
    measured = json.loads((out / "roblm_training.json").read_text())["measured"]   # accuracy decoded at the end
    assert measured["samples"] > 0 and 0 <= measured["full_acc"] <= measured["action_acc"] <= 1
    assert f"| {measured['action_acc']:.4f} | {measured['argument_acc']:.4f} | {measured['full_acc']:.4f} |" in card
    assert model.num_parameters() > 0
    assert not list(out.glob("optimizer*")) and not (out / "resume").exists()
    assert (out.parent / f"{out.name}.resume" / "optimizer.safetensors").is_file()   # beside it, for resuming


def test_generation_modes_and_constraints(prepared, checkpoint):
    m, _ = load_checkpoint(checkpoint[0])
    df = pd.read_parquet(prepared / "valid_unseen.parquet")
    prompts = list(zip(df.goal, df.context_scene_graph_symbols))
    words = [frozenset(w.strip() for w in t.split("=", 1)[1].rstrip("]").split(",")) for t in df.context_scene_knowledge_words]
    g1 = generate(m, prompts, GenerationConfig())
    g2 = generate(m, prompts, GenerationConfig(batch_size=5))
    assert g1.texts == g2.texts   # greedy: batching does not change results
    con = generate(m, prompts, GenerationConfig(constrained=True), words)
    for texts, allowed in zip(con.texts, words):
        p = parse_plan(texts[0])
        assert p.ok, texts[0]
        assert all(a in allowed for s in p.plan.steps for a in s.args)
    s = generate(m, prompts[:4], GenerationConfig(decoding="sample", num_samples=3, constrained=True), words[:4])
    assert [len(t) for t in s.texts] == [3, 3, 3, 3] and all(parse_plan(x).ok for t in s.texts for x in t)
    b = generate(m, prompts[:4], GenerationConfig(decoding="beam", num_beams=3, constrained=True), words[:4])
    assert all(parse_plan(t[0]).ok for t in b.texts)


def test_grammar_states(checkpoint):
    m, _ = load_checkpoint(checkpoint[0])
    g = PlanGrammar(m.tokenizer)
    args = g.args(frozenset({"sink", "soapbar"}))
    st = g.start()
    text = "0.PutObject(soapbar,sink)"
    for t in m.tokenizer.encode(text, add_special_tokens=False):
        assert t in g.allowed(st, args)
        st = g.advance(st, t, args)
    assert set(g.allowed(st, args)) == {g.space, g.eos}
    bad = m.tokenizer.encode("(", add_special_tokens=False)[0]
    assert bad not in g.allowed(g.start(), args)
    # a ban with the first argument only: at step 2, no PutObject of the soap bar, anywhere; elsewhere it is allowed
    from roblm.planners.base import Ban
    from roblm.planners.lm.grammar import ArgWords
    w = ArgWords(g, frozenset({"sink", "soapbar", "cloth"}), Ban(2, "PutObject", ("soapbar",)))

    def admits(text: str, step: int) -> bool:
        st = g.start(step)
        for t in m.tokenizer.encode(text, add_special_tokens=False):
            if t not in g.allowed(st, w):
                return False
            st = g.advance(st, t, w)
        return True
    assert admits("2.PutObject(cloth,sink)", 2) and admits("3.PutObject(soapbar,sink)", 3)
    assert not admits("2.PutObject(soapbar,sink)", 2) and not admits("2.PutObject(soapbar,cloth)", 2)


def test_generate_cli_goals_and_constraints(checkpoint, tmp_path, capsys):
    import json
    from roblm.cli import main
    checkpoint = checkpoint[0]
    out = tmp_path / "plans.jsonl"
    assert main(["generate", "--checkpoint", str(checkpoint), "--goal", "Put a clean apple in the fridge.",
                 "--goal", "Look at the book under the lamp.", "--constrained", "--objects",
                 "apple,fridge,sinkbasin,countertop,book,desklamp", "--out", str(out)]) == 0
    lines = [json.loads(x) for x in out.read_text().splitlines()]
    assert [x["goal"] for x in lines] == ["Put a clean apple in the fridge.", "Look at the book under the lamp."]
    for x in lines:
        p = parse_plan(x["plans"][0])
        assert p.ok and p.plan.steps
        assert {a for s in p.plan.steps for a in s.args} <= {"apple", "fridge", "sinkbasin", "countertop", "book",
                                                             "desklamp"}
    capsys.readouterr()
    assert main(["generate", "--checkpoint", str(checkpoint), "--goal", "x", "--constrained"]) == 2   # a user's error
    assert capsys.readouterr().err.strip().splitlines()[-1] == "roblm generate: --constrained with --goal needs --objects"
    assert main(["generate", "--checkpoint", str(checkpoint), "--goal", "x", "--constrained", "--debug"]) == 2
    assert "Traceback" in capsys.readouterr().err


def test_generate_cli_on_prepared_rows_matches_generate(prepared, checkpoint, tmp_path):
    import json
    from roblm.cli import main
    out = tmp_path / "rows.jsonl"
    assert main(["generate", "--checkpoint", str(checkpoint[0]), "--data", str(prepared), "--splits", "valid_unseen",
                 "--max-samples", "3", "--constrained", "--out", str(out)]) == 0
    lines = [json.loads(x) for x in out.read_text().splitlines()]
    rows = pd.read_parquet(prepared / "valid_unseen.parquet").head(3)
    assert [(x["trial_id"], x["annotation"]) for x in lines] == list(zip(rows.trial_id, rows.annotation))
    m, _ = load_checkpoint(checkpoint[0])
    col = "context_scene_graph_symbols"
    from roblm.dataset.samples import scene_words
    direct = generate(m, list(zip(rows.goal, rows[col])), GenerationConfig(constrained=True),
                      [scene_words(r) for r in rows.to_dict("records")])
    assert [x["plans"] for x in lines] == direct.texts


def test_steps_instructions_are_read_trained_on_and_read_back(prepared, tmp_path):
    """`--instructions steps`: Goal <SEP> Steps <BOS> Plan, recorded in the checkpoint, the evaluation's default."""
    from roblm.dataset.samples import STEPS_COLUMN, prompt
    from roblm.eval.config import OptionError, resolve_context
    from roblm.planners.lm.model import encode_sample
    row = pd.read_parquet(prepared / "valid_seen.parquet").iloc[0].to_dict()
    goal, context, steps = prompt(row, None, "steps")
    assert steps == row[STEPS_COLUMN] and steps.count(".") >= 2 and context == ""
    out = tmp_path / "steps"
    rec = train(TrainOptions(str(prepared), str(out), instructions="steps", model_config="tiny", vocab_size=400,
                             epochs=1, batch_size=16, progress=False, max_train_samples=32))
    m, training = load_checkpoint(out)
    assert training["instructions"] == "steps" and rec["instructions"] == "steps"
    ids, n = encode_sample(m.tokenizer, goal, "", None, steps)
    plain, _ = encode_sample(m.tokenizer, goal, "", None)
    assert ids[len(plain) - 1] == m.tokenizer.sep_token_id and n > len(plain)   # the goal, <SEP>, then the steps
    assert resolve_context(str(out), None, None, False) == ("none", False, "steps")
    with pytest.raises(OptionError, match="instructions steps"):
        resolve_context(str(out), None, None, False, "goal")


def test_first_instruction_is_the_goal_and_the_first_steps_description(prepared, tmp_path):
    """`--instructions first` (the paper's first-instruction model): the first of the annotation's step
    descriptions, where `steps` puts them all; trained on and read back as the checkpoint's setting."""
    from roblm.dataset.samples import FIRST_COLUMN, STEPS_COLUMN, prompt
    from roblm.eval.config import resolve_context
    df = pd.read_parquet(prepared / "valid_seen.parquet")
    for row in df.to_dict("records"):
        goal, _, first = prompt(row, None, "first")
        assert first == row[FIRST_COLUMN] and first and row[STEPS_COLUMN].startswith(first)
        assert first.count(".") <= row[STEPS_COLUMN].count(".")
    out = tmp_path / "first"
    train(TrainOptions(str(prepared), str(out), instructions="first", model_config="tiny", vocab_size=400,
                       epochs=1, batch_size=16, progress=False, max_train_samples=32))
    assert resolve_context(str(out), None, None, False) == ("none", False, "first")


def test_continuations_start_after_the_prefix_and_never_write_the_ban(prepared, checkpoint):
    """Replanning's decoding: the plan's first steps in the prompt tokenize as in training; the continuation
    starts at the next step number and never writes the banned step at its position."""
    from roblm.planners.base import Ban
    m, _ = load_checkpoint(checkpoint[0])
    tok = m.tokenizer
    df = pd.read_parquet(prepared / "valid_unseen.parquet")
    for plan in df.plan:
        first, rest = plan.split(" ", 1)
        assert tok.encode(first + " ", add_special_tokens=False) + tok.encode(rest, add_special_tokens=False) == \
            tok.encode(plan, add_special_tokens=False)
    prompts = list(zip(df.goal, df.context_scene_graph_symbols))
    words = [frozenset(w.strip() for w in t.split("=", 1)[1].rstrip("]").split(",")) for t in df.context_scene_knowledge_words]
    cfg = GenerationConfig(constrained=True)
    own = [parse_plan(t[0]).plan.steps for t in generate(m, prompts, cfg, words).texts]
    keep = [i for i, s in enumerate(own) if len(s) > 1]
    prefixes = [f"0.{own[i][0]}" for i in keep]
    bans = [Ban(1, own[i][1].action, own[i][1].args) for i in keep]   # the model's own next step, banned
    g = generate(m, [prompts[i] for i in keep], cfg, [words[i] for i in keep], prefixes=prefixes, bans=bans)
    assert keep
    for pre, ban, texts, i in zip(prefixes, bans, g.texts, keep):
        assert texts[0].startswith("1.")
        whole = parse_plan(f"{pre} {texts[0]}")
        assert whole.ok and whole.plan.steps[0] == own[i][0]
        assert (whole.plan.steps[1].action, whole.plan.steps[1].args) != (ban.action, ban.args)
        assert all(a in words[i] for s in whole.plan.steps for a in s.args)
    banned_only = Ban(0, "GotoLocation", (sorted(words[0])[0],))   # a one-word scene: the action itself goes
    one = generate(m, prompts[:1], cfg, [frozenset(banned_only.args)], bans=[banned_only])
    assert not one.texts[0][0].startswith("0.GotoLocation(")


def test_sampler_draws_from_transformers_top_k_top_p_distribution():
    """The sampler (drawn over the k best tokens) against transformers' TopK + TopP warpers' distribution."""
    from transformers import TopKLogitsWarper, TopPLogitsWarper
    from roblm.planners.lm.generate import TopKTopPSampler
    torch.manual_seed(0)
    scores = torch.randn(1, 50) * 2
    ref = TopPLogitsWarper(0.9)(None, TopKLogitsWarper(10)(None, scores.clone())).softmax(-1)[0]
    s = TopKTopPSampler(10, 0.9, eos=0)
    picked = s(None, scores.expand(10000, -1).clone())
    assert (picked.isfinite().sum(-1) == 1).all()   # one token left per row
    freq = torch.bincount(picked.argmax(-1), minlength=50).float() / 10000
    assert set(freq.nonzero().flatten().tolist()) <= set(ref.nonzero().flatten().tolist())
    assert torch.allclose(freq, ref, atol=0.02) and ref.count_nonzero() > 1


def test_ranked_samples_are_the_same_draws_most_likely_first(prepared, checkpoint):
    m, _ = load_checkpoint(checkpoint[0])
    df = pd.read_parquet(prepared / "valid_unseen.parquet").head(6)
    prompts = list(zip(df.goal, df.context_scene_graph_symbols))
    plain = generate(m, prompts, GenerationConfig(decoding="sample", num_samples=5)).texts
    ranked = generate(m, prompts, GenerationConfig(decoding="sample", num_samples=5, rank=True)).texts
    tok = m.tokenizer
    for p, a, b in zip(prompts, plain, ranked):
        assert sorted(a) == sorted(b)
        lps = []
        for text in b:   # the plan's log-likelihood, <EOS> included, from one forward pass
            ids, n = encode_sample(tok, p[0], p[1], text)
            with torch.no_grad():
                logits = m.model(torch.tensor([ids])).logits[0]
            lp = torch.log_softmax(logits[n - 1:-1], -1).gather(-1, torch.tensor(ids[n:])[:, None]).sum()
            lps.append(float(lp))
        assert all(x >= y - 1e-3 for x, y in zip(lps, lps[1:])), lps


def test_in_place_cache_gives_the_plans_of_transformers_cache(prepared, checkpoint, monkeypatch):
    """Greedy and sampled plans (shared prompt cache, rows repeated) with the in-place cache equal those with
    transformers' DynamicCache, also across the buffers' growth (GROW shrunk to 3 positions)."""
    from transformers import DynamicCache
    from roblm.planners.lm import generate as g
    m, _ = load_checkpoint(checkpoint[0])
    df = pd.read_parquet(prepared / "valid_unseen.parquet").head(6)
    prompts = list(zip(df.goal, df.context_scene_graph_symbols))
    cfgs = (GenerationConfig(), GenerationConfig(decoding="sample", num_samples=4, rank=True),
            GenerationConfig(decoder="transformers"),
            GenerationConfig(decoding="sample", num_samples=4, rank=True, decoder="transformers"))
    monkeypatch.setattr(g.InPlaceLayer, "GROW", 3)
    ours = [generate(m, prompts, c).texts for c in cfgs]
    monkeypatch.setattr(g, "in_place_cache", lambda: DynamicCache(config=m.model.config))
    assert ours == [generate(m, prompts, c).texts for c in cfgs]


def test_own_loop_gives_transformers_plans_in_fewer_model_calls(prepared, checkpoint, monkeypatch):
    """roblm's loop (forced tokens fed with the chosen one, finished rows dropped) writes the plans transformers'
    generate writes: greedy, constrained, continuations with a ban, and sampling with k=1 (ranked); in under half
    the model calls when constrained (a step's number, dot and brackets cost none)."""
    from roblm.planners.base import Ban
    from roblm.planners.lm import decoder
    m, _ = load_checkpoint(checkpoint[0])
    df = pd.read_parquet(prepared / "valid_unseen.parquet").head(21)   # three batches of 7
    prompts = list(zip(df.goal, df.context_scene_graph_symbols))
    words = [frozenset(w.strip() for w in t.split("=", 1)[1].rstrip("]").split(",")) for t in df.context_scene_knowledge_words]
    calls = []
    hook = m.model.register_forward_hook(lambda *a: calls.append(1))
    runs = {}
    for name in ("roblm", "transformers"):
        con = GenerationConfig(constrained=True, batch_size=7, decoder=name)
        runs[name] = [generate(m, prompts, GenerationConfig(batch_size=7, decoder=name)).texts]
        n0 = len(calls)
        runs[name].append(generate(m, prompts, con, words).texts)
        runs[name].append(len(calls) - n0)
        first = [parse_plan(t[0]).plan.steps for t in runs[name][1]]
        keep = [i for i, st in enumerate(first) if len(st) > 1]
        runs[name].append(generate(m, [prompts[i] for i in keep], con, [words[i] for i in keep],
                                   prefixes=[f"0.{first[i][0]}" for i in keep],
                                   bans=[Ban(1, first[i][1].action, first[i][1].args) for i in keep]).texts)
        runs[name].append(generate(m, prompts[:6], GenerationConfig(decoding="sample", num_samples=3, top_k=1,
                                                                    rank=True, constrained=True, decoder=name),
                                   words[:6]).texts)
    hook.remove()
    ours, theirs = runs["roblm"], runs["transformers"]
    assert ours[:2] == theirs[:2] and ours[3:] == theirs[3:]
    assert any(len(t[0]) for t in ours[1])
    assert ours[2] < theirs[2] / 2, (ours[2], theirs[2])
    # finished rows leaving the batch at once, or never, change no plan; continuations of 0-3 given steps end at
    # different calls (this barely trained model writes every plan to the 20-step limit)
    from transformers import Cache
    own = [parse_plan(t[0]).plan.steps for t in ours[1]]
    prefixes = [" ".join(f"{j}.{st[j]}" for j in range(min(i % 4, len(st)))) for i, st in enumerate(own)]
    drops = []
    select = Cache.batch_select_indices
    monkeypatch.setattr(Cache, "batch_select_indices", lambda self, idx: (drops.append(len(idx)), select(self, idx))[1])
    con = GenerationConfig(constrained=True)
    plans = []
    for share in (0.0, 2.0):
        monkeypatch.setattr(decoder, "DROP_SHARE", share)
        drops.clear()
        plans.append(generate(m, prompts, con, words, prefixes=prefixes).texts)
        assert bool(drops) == (share == 0.0)
    assert plans[0] == plans[1] == generate(m, prompts, GenerationConfig(constrained=True, decoder="transformers"),
                                            words, prefixes=prefixes).texts


def test_an_ensemble_chooses_from_the_mean_of_its_checkpoints_log_probabilities(prepared, checkpoint, monkeypatch, capsys):
    """A checkpoint with itself writes its own plans (greedy, constrained, ranked samples, and rows dropped mid-way,
    each member's cache re-indexed); two checkpoints' logits are the mean of their log-softmax; transformers'
    generate is refused."""
    import copy
    from roblm.planners.lm import decoder
    from roblm.planners.lm.ensemble import Ensemble, load_models
    one, _ = load_models([checkpoint[0]])
    two, training = load_models([checkpoint[0], checkpoint[0]])
    assert training["context"] == "scene_graph" and training["symbols"]   # the first checkpoint's settings
    assert isinstance(two.model, Ensemble) and not isinstance(one.model, Ensemble)
    df = pd.read_parquet(prepared / "valid_unseen.parquet")
    prompts = list(zip(df.goal, df.context_scene_graph_symbols))
    words = [frozenset(w.strip() for w in t.split("=", 1)[1].rstrip("]").split(",")) for t in df.context_scene_knowledge_words]
    monkeypatch.setattr(decoder, "DROP_SHARE", 0.0)
    prefixes = [" ".join(f"{j}.GotoLocation(countertop)" for j in range(i % 3)) for i in range(len(prompts))]
    for cfg, kw in ((GenerationConfig(), {}), (GenerationConfig(constrained=True), dict(prefixes=prefixes)),
                    (GenerationConfig(decoding="sample", num_samples=4, rank=True, constrained=True), {})):
        w = words if cfg.constrained else None
        assert generate(two, prompts, cfg, w, **kw).texts == generate(one, prompts, cfg, w, **kw).texts
    other = copy.deepcopy(one.model)
    with torch.no_grad():
        for p in other.parameters():
            p.add_(0.05 * torch.randn_like(p))
    ens = Ensemble([one.model, other])
    ids = torch.tensor([one.tokenizer.encode(df.goal[0])])
    from roblm.planners.lm.generate import in_place_cache
    got = ens(input_ids=ids, cache=ens.new_cache(in_place_cache), use_cache=True).logits
    want = (torch.log_softmax(one.model(input_ids=ids).logits, -1) + torch.log_softmax(other(input_ids=ids).logits, -1)) / 2
    assert torch.allclose(got, want, atol=1e-5)
    with pytest.raises(ValueError, match="roblm's loop only"):
        generate(two, prompts[:2], GenerationConfig(decoding="beam", num_samples=2))
    from roblm.cli import main
    capsys.readouterr()
    assert main(["generate", "--checkpoint", str(checkpoint[0]), "--ensemble", str(checkpoint[0]), "--goal", "x",
                 "--decoder", "transformers"]) == 2
    assert "--ensemble: roblm's loop only" in capsys.readouterr().err


def test_configurations_sharing_a_model_share_identical_generations(prepared, checkpoint, monkeypatch):
    """Two planners of one process (a sweep's configurations) asking for the same batch get the plans the first
    generated, without decoding again; another decoding or another batch decodes."""
    from roblm.dataset.samples import load_samples
    from roblm.eval.config import EvalConfig
    from roblm.planners.lm import generate as gen_module
    from roblm.planners.lm import planner as planner_module
    from roblm.planners.lm.planner import RobLMPlanner
    from tests.conftest import LAYOUTS, SAMPLE
    rows = load_samples(str(prepared), ("valid_unseen",))["valid_unseen"][:6]
    calls = []
    real = gen_module.generate_for
    monkeypatch.setattr(gen_module, "generate_for", lambda *a, **k: calls.append(1) or real(*a, **k))
    monkeypatch.setattr(planner_module, "_GENERATED", type(planner_module._GENERATED)())
    base = dict(checkpoint=str(checkpoint[0]), data=str(prepared), alfred=str(SAMPLE), layouts=str(LAYOUTS),
                splits=("valid_unseen",),
                context="scene_graph", symbols=True, constrained=True)
    a = RobLMPlanner(EvalConfig(**base))
    b = RobLMPlanner(EvalConfig(**base, replan=2))          # replanning's first plan: the same request
    c = RobLMPlanner(EvalConfig(**{**base, "constrained": False}))
    first = a.plan(rows)
    assert [p.texts for p in b.plan(rows)] == [p.texts for p in first] and len(calls) == 1
    assert [p.seconds for p in b.plan(rows)] == [p.seconds for p in first]   # the seconds it took to generate
    c.plan(rows)
    a.plan(rows[:3])
    assert len(calls) == 3
