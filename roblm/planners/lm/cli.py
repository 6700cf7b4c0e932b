"""`roblm train` and `roblm generate`: their options, without importing torch until a command runs."""
from __future__ import annotations

import json
import sys
from pathlib import Path

from roblm.dataset.graph2nl import CONTEXT_MODES
from roblm.planners.lm.options import ENSEMBLE_HELP, add_decoding_args, decoding_config


def register_train(sub) -> None:
    p = sub.add_parser("train", help="train a RobLM checkpoint on a prepared dataset")
    p.add_argument("--data", required=True, help="output folder of `roblm prepare`")
    p.add_argument("--out", required=True, help="checkpoint folder (save_pretrained, safetensors)")
    p.add_argument("--context", default="none", choices=list(CONTEXT_MODES))
    p.add_argument("--symbols", action="store_true", help="context in 3-letter relation symbols instead of words")
    p.add_argument("--instructions", default="goal", choices=["goal", "steps"],
                   help="goal: the goal sentence; steps: the goal and ALFRED's step-by-step descriptions "
                        "(Goal <SEP> Steps [<SEP> Context] <BOS> Plan)")
    src = p.add_mutually_exclusive_group(required=True)
    src.add_argument("--model", help="pretrained weights: HF id (gpt2) or local folder")
    src.add_argument("--model-config", help="build GPT-2 from a preset: tiny, small, medium, gpt2-124m")
    p.add_argument("--symbol-tokens", action="store_true", help="add the 64 relation symbols as single tokens")
    p.add_argument("--vocab-size", type=int, default=4096, help="BPE vocabulary for presets")
    p.add_argument("--epochs", type=float, default=None, help="default 2 (pretrained) / 4 (preset)")
    p.add_argument("--lr", type=float, default=None, help="default 5e-5 (pretrained) / 1e-3 (preset)")
    p.add_argument("--batch-size", type=int, default=32)
    p.add_argument("--max-length", type=int, default=768, help="longer samples are left out (and counted)")
    p.add_argument("--loss", default="plan", choices=["plan", "all"], help="loss on plan tokens or whole sequence")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--max-train-samples", type=int, default=None, help="subsample the training split")
    p.add_argument("--max-minutes", type=float, default=None, help="stop and checkpoint after this long")
    p.add_argument("--max-steps", type=int, default=None,
                   help="stop and checkpoint after this many optimizer steps in all (the same model on every "
                        "machine, unlike --max-minutes)")
    p.add_argument("--card-samples", type=int, default=200,
                   help="valid_seen samples decoded greedily at the end for the model card's accuracy (0: none)")
    p.add_argument("--threads", type=int, default=None, help="torch CPU threads")
    p.add_argument("--device", default=None, help="cpu or cuda (default: cuda where available)")
    p.add_argument("--no-progress", action="store_true")

    def run(args) -> int:
        from roblm.planners.lm.train import TrainOptions, train
        r = train(TrainOptions(args.data, args.out, args.context, args.symbols, args.instructions, args.model, args.model_config,
                               args.symbol_tokens, args.vocab_size, args.epochs, args.lr, args.batch_size,
                               args.max_length, args.loss, seed=args.seed, max_train_samples=args.max_train_samples,
                               max_minutes=args.max_minutes, max_steps=args.max_steps, threads=args.threads,
                               device=args.device,
                               progress=not args.no_progress, card_samples=args.card_samples))
        print(json.dumps({k: r[k] for k in ("train_samples", "steps_done", "history", "seconds", "measured")
                          if k in r}, indent=2))
        return 0
    p.set_defaults(func=run)


def register_generate(sub) -> None:
    p = sub.add_parser("generate", help="plans for goals (given, or a prepared split), one JSON line each")
    p.add_argument("--checkpoint", required=True, help="checkpoint folder from `roblm train`")
    p.add_argument("--ensemble", default="", metavar="CKPT[,CKPT...]", help=ENSEMBLE_HELP)
    p.add_argument("--goal", action="append", default=[], help="a goal text (repeatable)")
    p.add_argument("--context", default="", help="with --goal: the context text (Graph2NL)")
    p.add_argument("--objects", default="", help="with --goal --constrained: comma-separated allowed argument words")
    p.add_argument("--data", default=None, help="instead of --goal: output folder of `roblm prepare`")
    p.add_argument("--splits", default="valid_unseen", help="with --data")
    p.add_argument("--max-samples", type=int, default=None, help="with --data: the first N annotations")
    add_decoding_args(p)
    p.add_argument("--out", default=None, help="JSON lines file (default: stdout)")

    def run(args) -> int:
        import json

        from roblm.errors import UserError
        from roblm.planners.lm.generate import generate, generate_for
        from roblm.planners.lm.ensemble import load_models
        cfg = decoding_config(args)
        ensemble = [c for c in args.ensemble.split(",") if c]
        if ensemble and (cfg.decoding == "beam" or cfg.decoder != "roblm"):
            raise UserError("--ensemble: roblm's loop only (--decoding greedy or sample, --decoder roblm)")
        for option, c in [("--checkpoint", args.checkpoint)] + [("--ensemble", c) for c in ensemble]:
            if not (Path(c) / "model.safetensors").is_file():
                raise UserError(f"{option} {c}: no model.safetensors (a checkpoint folder from roblm train)")
        try:
            m, training = load_models([args.checkpoint, *ensemble])
        except (ValueError, OSError) as e:
            raise UserError(f"--ensemble: {e}") from e
        if args.data:   # the prepared rows, exactly as `roblm evaluate` prompts them
            from roblm.dataset.samples import context_column, domain_words, load_samples
            col = context_column(training.get("context", "none"), training.get("symbols", False))
            rows = [r for rs in load_samples(args.data, tuple(args.splits.split(",")), args.max_samples).values()
                    for r in rs]
            texts, seconds = generate_for(m, rows, col, cfg, domain_words(rows), training.get("instructions", "goal"))
            keys = [{"split": r["split"], "trial_id": r["trial_id"], "annotation": int(r["annotation"])} for r in rows]
        elif args.goal:
            allowed = frozenset(w.strip().lower() for w in args.objects.split(",") if w.strip())
            if args.constrained and not allowed:
                raise UserError("--constrained with --goal needs --objects")
            g = generate(m, [(goal, args.context) for goal in args.goal], cfg,
                         [allowed] * len(args.goal) if cfg.constrained else None)
            texts, seconds = g.texts, g.seconds
            keys = [{"goal": goal} for goal in args.goal]
        else:
            raise UserError("give --goal TEXT or --data DIR")
        lines = [json.dumps(k | {"plans": t}) for k, t in zip(keys, texts)]
        if args.out:
            Path(args.out).write_text("\n".join(lines) + "\n")
        else:
            print("\n".join(lines))
        n = sum(len(t) for t in texts)
        print(json.dumps({"plans": n, "seconds": round(seconds, 3), "plans_per_s": round(n / seconds, 1) if seconds else None}),
              file=sys.stderr)
        return 0
    p.set_defaults(func=run)
