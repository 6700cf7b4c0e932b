"""Decoding settings of RobLM plans (no torch: commands and options import this, not the decoder)."""
from __future__ import annotations

from dataclasses import dataclass

DECODINGS = ("greedy", "sample", "beam")
DECODERS = ("roblm", "transformers")
ENSEMBLE_HELP = ("more checkpoints of the same tokenizer and training settings, comma-separated: each token is "
                 "chosen from the mean of every checkpoint's log-probabilities (roblm's loop: greedy or sample)")


@dataclass
class GenerationConfig:
    decoding: str = "greedy"       # greedy | sample | beam
    num_samples: int = 1           # sample: plans per goal
    top_k: int = 10                # the paper's sampling settings
    top_p: float = 0.9
    num_beams: int = 4
    constrained: bool = False
    batch_size: int = 64
    max_new_tokens: int = 256
    seed: int = 0
    rank: bool = False             # sample: each prompt's plans ordered by their likelihood, most likely first
    decoder: str = "roblm"         # greedy and sample: roblm's loop (roblm.planners.lm.decoder) or transformers'


def add_decoding_args(p) -> None:
    """The decoding options `roblm generate` and `roblm evaluate` share."""
    p.add_argument("--decoding", default="greedy", choices=list(DECODINGS))
    p.add_argument("--num-samples", type=int, default=1, help="sample: plans per goal")
    p.add_argument("--top-k", type=int, default=10, help="sample: top-k (the paper: 10)")
    p.add_argument("--top-p", type=float, default=0.9, help="sample: nucleus p (the paper: 0.9)")
    p.add_argument("--num-beams", type=int, default=4, help="beam: beams")
    p.add_argument("--constrained", action="store_true", help="grammar- and scene-constrained decoding (roblm; "
                   "--planner llm with --llm-backend hf: any local model, through xgrammar)")
    p.add_argument("--batch-size", type=int, default=64)
    p.add_argument("--max-new-tokens", type=int, default=256, help="longest plan, in tokens")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--decoder", default="roblm", choices=list(DECODERS),
                   help="greedy and sample: roblm's loop (one model call per choice: the tokens the plan grammar "
                        "forces are fed with the chosen one; finished rows leave the batch) or transformers' "
                        "generate, one call per token (beam search always)")


def decoding_config(args) -> GenerationConfig:
    return GenerationConfig(args.decoding, args.num_samples, args.top_k, args.top_p, args.num_beams,
                            args.constrained, args.batch_size, args.max_new_tokens, args.seed,
                            decoder=args.decoder)
