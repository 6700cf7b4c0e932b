"""RobLM models: pretrained GPT-2 from the hub or a local folder, or GPT-2 built from a preset with a BPE
tokenizer trained on the ALFRED corpus; checkpoints are safetensors folders."""
from __future__ import annotations

import itertools
import json
from dataclasses import dataclass
from pathlib import Path
from typing import Iterable

import torch
from tokenizers import AddedToken, Tokenizer, decoders, models, pre_tokenizers, trainers
from transformers import AutoModelForCausalLM, AutoTokenizer, GPT2Config, GPT2LMHeadModel, PreTrainedTokenizerFast

from roblm.dataset.graph2nl import DISTANCE, PITCH, YAW
from roblm.dataset.plan import BOS, EOS, SEP
from roblm.errors import MissingInput
from roblm.options import OptionError

PAD = "<PAD>"
SPECIAL = [PAD, SEP, BOS, EOS]
# The 64 relation symbols of Graph2NL's condensed form (distance x pitch x yaw).
SYMBOLS = tuple(d + p + y for (_, _, d), p, y in itertools.product(DISTANCE, PITCH.values(), YAW.values()))
PRESETS = {
    "tiny": dict(n_layer=2, n_head=4, n_embd=128),
    "small": dict(n_layer=4, n_head=4, n_embd=256),
    "medium": dict(n_layer=6, n_head=8, n_embd=384),
    "gpt2-124m": dict(n_layer=12, n_head=12, n_embd=768),
}
TRAINING_CONFIG = "roblm_training.json"


@dataclass
class LoadedModel:
    model: GPT2LMHeadModel
    tokenizer: PreTrainedTokenizerFast
    source: str            # preset name, hub id or folder


def train_tokenizer(texts: Iterable[str], vocab_size: int = 4096, symbol_tokens: bool = False) -> PreTrainedTokenizerFast:
    """Byte-level BPE trained on the corpus; punctuation and digits are pieces of their own, so plan syntax
    (`3.PutObject(plate,cabinet)`) always tokenizes the same way (constrained decoding relies on it)."""
    tok = Tokenizer(models.BPE())
    tok.pre_tokenizer = pre_tokenizers.Sequence([
        pre_tokenizers.Punctuation(behavior="isolated"), pre_tokenizers.Digits(individual_digits=True),
        pre_tokenizers.ByteLevel(add_prefix_space=False, use_regex=True)])
    tok.decoder = decoders.ByteLevel()
    trainer = trainers.BpeTrainer(vocab_size=vocab_size, special_tokens=SPECIAL, show_progress=False,
                                  initial_alphabet=pre_tokenizers.ByteLevel.alphabet())
    tok.train_from_iterator(texts, trainer)
    fast = PreTrainedTokenizerFast(tokenizer_object=tok, pad_token=PAD, bos_token=BOS, eos_token=EOS, sep_token=SEP)
    if symbol_tokens:
        fast.add_tokens([AddedToken(s, single_word=True, lstrip=True) for s in SYMBOLS])
    fast.padding_side = "left"
    return fast


def build_model(preset: str, tokenizer: PreTrainedTokenizerFast, n_positions: int = 1024, seed: int = 0) -> GPT2LMHeadModel:
    """A randomly initialised GPT-2 of a preset size for this tokenizer."""
    if preset not in PRESETS:
        raise OptionError(f"--model-config {preset!r}: one of {', '.join(PRESETS)}")
    torch.manual_seed(seed)
    cfg = GPT2Config(vocab_size=len(tokenizer), n_positions=n_positions, bos_token_id=tokenizer.bos_token_id,
                     eos_token_id=tokenizer.eos_token_id, pad_token_id=tokenizer.pad_token_id, **PRESETS[preset])
    return GPT2LMHeadModel(cfg)


def load_pretrained(name: str, symbol_tokens: bool = False) -> LoadedModel:
    """Pretrained weights (`gpt2`, any causal-LM hub id, or a local folder), with RobLM's special tokens added."""
    tok = AutoTokenizer.from_pretrained(name)
    model = AutoModelForCausalLM.from_pretrained(name, use_safetensors=True)
    added = tok.add_special_tokens({"pad_token": PAD, "bos_token": BOS, "eos_token": EOS, "sep_token": SEP})
    if symbol_tokens:
        added += tok.add_tokens([AddedToken(s, single_word=True, lstrip=True) for s in SYMBOLS])
    if added:
        model.resize_token_embeddings(len(tok))
    tok.padding_side = "left"
    model.config.pad_token_id, model.config.eos_token_id = tok.pad_token_id, tok.eos_token_id
    return LoadedModel(model, tok, name)


def save_checkpoint(m: LoadedModel, folder: str | Path, training: dict) -> None:
    """`save_pretrained` folder as the HF ecosystem expects it: safetensors weights, tokenizer,
    `generation_config.json` (greedy, stopping at `<EOS>`, the decoding `roblm evaluate` defaults to), a model
    card (`README.md`) and the training configuration."""
    from transformers import GenerationConfig
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    m.model.generation_config = GenerationConfig(
        do_sample=False, num_beams=1, max_new_tokens=256, bos_token_id=m.tokenizer.bos_token_id,
        eos_token_id=m.tokenizer.eos_token_id, pad_token_id=m.tokenizer.pad_token_id)
    m.model.save_pretrained(folder, safe_serialization=True)
    m.tokenizer.save_pretrained(folder)
    (folder / TRAINING_CONFIG).write_text(json.dumps(training, indent=2, sort_keys=True))
    (folder / "README.md").write_text(model_card(m, training))


def model_card(m: LoadedModel, training: dict) -> str:
    """What the checkpoint is, what it reads and writes, how it was trained and what it measured."""
    o = training
    hist = training.get("history", [])
    cfg = m.model.config
    ctx = training.get("context", "none")
    r4 = lambda v: f"{v:.4f}" if isinstance(v, float) else v
    rows = "\n".join(f"| {h.get('epoch')} | {h.get('step')} | {r4(h.get('train_loss'))} | {r4(h.get('valid_seen_loss'))} |"
                     for h in hist if isinstance(h, dict))
    return f"""---
library_name: transformers
pipeline_tag: text-generation
tags: [robotics, task-planning, alfred, roblm]
---
# RobLM checkpoint ({ctx} context)

A GPT-2 causal language model ({cfg.n_layer} layers, {cfg.n_head} heads, {cfg.n_embd} dimensions,
{m.model.num_parameters():,} parameters; from `{o.get("model") or o.get("model_config") or m.source}`) trained
by `roblm train` to plan ALFRED tasks as in *Learning to Reason over Scene Graphs* (RobLM).

- **Data**: ALFRED 2.1.0 trajectories, prepared by `roblm prepare`: one sample per annotation of the train
  split ({training.get("train_samples", "?")} used), the valid_seen split for the validation loss.
- **Input**: `Goal [<SEP> Steps] [<SEP> Context] <BOS>`; instructions `{training.get("instructions", "goal")}`
  (`steps`: ALFRED's step-by-step descriptions after the goal); context
  `{ctx}`{" in 3-letter relation symbols" if training.get("symbols") else ""}
  (Graph2NL: `none`, `scene_knowledge`, `scene_graph` or `full`).
- **Output**: `0.GotoLocation(countertop) 1.PickupObject(soap) ... <EOS>`: ALFRED's high-level actions with
  object-type words; `generation_config.json` decodes greedily up to `<EOS>`.
- **Training**: loss on {o.get("loss", "plan")} tokens, {o.get("epochs")} epochs, learning rate {o.get("lr")},
  batch {o.get("batch_size")}, seed {o.get("seed")}; {training.get("seconds", "?")} s.

| epoch | step | train loss | valid_seen loss |
| --- | --- | --- | --- |
{rows}

{_measured(training.get("measured"))}

Full evaluations (both validation splits, task success in the simulator) come from `roblm evaluate
--checkpoint <this folder> --simulate` or `jobs/eval.py`, which write them to their run folder.

Load: `AutoModelForCausalLM.from_pretrained(folder)`, `AutoTokenizer.from_pretrained(folder)`
(or `roblm.planners.lm.model.load_checkpoint`).
"""


def _measured(m: dict | None) -> str:
    if not m:
        return "Measured accuracy: not measured at training time (`roblm train --card-samples 0`, or no valid_seen)."
    return (f"Measured at the end of training, {m['decoding']} decoding of the first {m['samples']} {m['split']} "
            f"samples (the paper's accuracies, share of plans right as a whole):\n\n"
            f"| action accuracy | argument accuracy | full-plan accuracy |\n| --- | --- | --- |\n"
            f"| {m['action_acc']:.4f} | {m['argument_acc']:.4f} | {m['full_acc']:.4f} |")


def load_checkpoint(folder: str | Path) -> tuple[LoadedModel, dict]:
    """A checkpoint written by `save_checkpoint` (safetensors only: nothing is unpickled), through the Auto
    classes, so any causal LM `roblm train --model` fine-tuned loads."""
    folder = Path(folder)
    if not (folder / "model.safetensors").is_file():
        raise MissingInput(f"{folder}: no model.safetensors (a roblm checkpoint folder is expected)")
    tok = AutoTokenizer.from_pretrained(folder)
    tok.padding_side = "left"
    model = AutoModelForCausalLM.from_pretrained(folder, use_safetensors=True)
    training = json.loads((folder / TRAINING_CONFIG).read_text()) if (folder / TRAINING_CONFIG).is_file() else {}
    return LoadedModel(model, tok, str(folder)), training


def encode_sample(tok: PreTrainedTokenizerFast, goal: str, context: str, plan: str | None, steps: str = ""
                  ) -> tuple[list[int], int]:
    """Token ids of `Goal [<SEP> Steps] [<SEP> Context] <BOS> [Plan <EOS>]` and the prompt's length; specials are
    joined as ids so that no stray space token sits before them."""
    ids = tok.encode(" ".join(goal.split()), add_special_tokens=False)
    if steps:
        ids += [tok.sep_token_id] + tok.encode(steps, add_special_tokens=False)
    if context:
        ids += [tok.sep_token_id] + tok.encode(context, add_special_tokens=False)
    ids.append(tok.bos_token_id)
    n_prompt = len(ids)
    if plan is not None:
        ids += tok.encode(plan, add_special_tokens=False) + [tok.eos_token_id]
    return ids, n_prompt
