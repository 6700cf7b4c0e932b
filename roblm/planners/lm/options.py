"""Decoding settings of RobLM plans (no torch: commands and options import this, not the decoder)."""
from __future__ import annotations

from dataclasses import dataclass

from roblm import storage
from roblm.errors import MissingInput
from roblm.options import OptionError, add_options, opt, pick, required

from roblm.dataset.graph2nl import CONTEXT_MODES
from roblm.dataset.options import ReadOptions
from roblm.dataset.samples import INSTRUCTIONS

DECODINGS = ("greedy", "sample", "beam")
DECODERS = ("roblm", "transformers")
ENSEMBLE_HELP = ("more checkpoints of the same tokenizer and training settings, comma-separated: each token is "
                 "chosen from the mean of every checkpoint's log-probabilities (roblm's loop: greedy or sample)")


@dataclass
class CheckpointOptions:
    """Which RobLM checkpoint plans (with an ensemble's further members)."""

    checkpoint: str | None = opt("", "checkpoint folder from `roblm train` (--planner roblm)")
    ensemble: tuple = opt((), ENSEMBLE_HELP, metavar="CKPT[,CKPT...]")


@dataclass
class GenerationConfig:
    """How plans are decoded (the options `roblm generate`, `roblm evaluate` and `jobs/eval.py` share)."""

    decoding: str = opt("greedy", "greedy, sample or beam", choices=DECODINGS)
    num_samples: int = opt(1, "sample: plans per goal")
    top_k: int = opt(10, "sample: top-k (the paper: 10)")
    top_p: float = opt(0.9, "sample: nucleus p (the paper: 0.9); the llm planner sends it as top_p")
    num_beams: int = opt(4, "beam: beams")
    constrained: bool = opt(False, "grammar- and scene-constrained decoding (roblm; --planner llm with --llm-backend "
                            "hf: any local model, through xgrammar)")
    batch_size: int = opt(64, "prompts per generation batch")
    max_new_tokens: int = opt(256, "longest plan, in tokens (the llm planner sends it as max_tokens)")
    seed: int = opt(0, "seed for sampling")
    rank: bool = False             # sample: each prompt's plans ordered by their likelihood, most likely first
    decoder: str = opt("roblm", "greedy and sample: roblm's loop (one model call per choice: the tokens the plan "
                       "grammar forces go with the chosen one; finished rows leave the batch) or transformers' "
                       "generate, one call per token (beam search always)", choices=DECODERS)


def add_decoding_args(p) -> None:
    """The decoding options, as every command that decodes takes them."""
    add_options(p, GenerationConfig)


def decoding_config(args) -> GenerationConfig:
    return GenerationConfig(**pick(GenerationConfig, args))


@dataclass
class TrainOptions(ReadOptions):
    """`roblm train`'s options: the data, what the model reads (ReadOptions), the model to start from, and the
    schedule."""

    data: str                             # --data (SampleOptions')
    out: str = required("checkpoint folder (save_pretrained, safetensors)")
    model: str | None = opt(None, "pretrained weights: HF id (gpt2) or local folder (or --model-config)")
    model_config: str | None = opt(None, "build GPT-2 from a preset: tiny, small, medium, gpt2-124m (or --model)")
    symbol_tokens: bool = opt(False, "add the 64 relation symbols as single tokens")
    vocab_size: int = opt(4096, "BPE vocabulary for presets")
    epochs: float | None = opt(None, "default 2 (pretrained, the paper) / 4 (preset)")
    lr: float | None = opt(None, "default 5e-5 (pretrained, the paper) / 1e-3 (preset)")
    batch_size: int = opt(32, "samples per optimizer step")
    max_length: int = opt(768, "longer samples are left out (and counted)")
    loss: str = opt("plan", "loss on the plan tokens only, or on the whole sequence", choices=("plan", "all"))
    warmup: float = opt(0.05, "share of the steps the learning rate warms up over")
    weight_decay: float = opt(0.01, "AdamW's weight decay")
    seed: int = opt(0, "seed of the initialisation, the batches and the subsample")
    max_train_samples: int | None = opt(None, "subsample the training split")
    max_minutes: float | None = opt(None, "stop and checkpoint after this long")
    max_steps: int | None = opt(None, "stop and checkpoint after this many optimizer steps in all (the same model on "
                                "every machine, unlike --max-minutes)")
    eval_samples: int = opt(400, "valid_seen samples for the evaluation loss")
    card_samples: int = opt(200, "valid_seen samples decoded greedily at the end for the model card's accuracy "
                            "(0: none)")
    threads: int | None = opt(None, "torch CPU threads")
    device: str | None = opt(None, "cpu or cuda (default: cuda where available)")
    progress: bool = True

    def __post_init__(self):
        self.read_defaults()
        if (self.model is None) == (self.model_config is None):
            raise OptionError("--model or --model-config: the weights to start from, or a preset to build (one)")
        for name, choices in (("loss", ("plan", "all")), ("instructions", INSTRUCTIONS), ("context", CONTEXT_MODES)):
            if getattr(self, name) not in choices:
                raise OptionError(f"--{name} {getattr(self, name)!r}: one of {', '.join(choices)}")
        if not storage.is_file(storage.join(self.data, "train.parquet")):
            raise MissingInput(f"--data: {self.data}/train.parquet not found (run roblm prepare)")
