"""`roblm train` and `roblm generate`: their options, without importing torch until a command runs."""
from __future__ import annotations

import json
import sys
from pathlib import Path

from roblm.options import add_options, add_progress_flag, pick
from roblm.dataset.options import SampleOptions
from roblm.planners.lm.options import CheckpointOptions, TrainOptions, add_decoding_args, decoding_config


def register_train(sub) -> None:
    p = sub.add_parser("train", help="train a RobLM checkpoint on a prepared dataset")
    add_options(p, SampleOptions, only=("data",), defaults={"data": None})
    add_options(p, TrainOptions)
    add_progress_flag(p)

    def run(args) -> int:
        from roblm.errors import UserError
        from roblm.planners.lm.train import train
        if not args.data:
            raise UserError("--data: the output folder of `roblm prepare` to train on")
        r = train(TrainOptions(args.data, **pick(TrainOptions, args), progress=not args.no_progress))
        print(json.dumps({k: r[k] for k in ("train_samples", "steps_done", "history", "seconds", "measured")
                          if k in r}, indent=2))
        return 0
    p.set_defaults(func=run)


def register_generate(sub) -> None:
    p = sub.add_parser("generate", help="plans for goals (given, or a prepared split), one JSON line each")
    add_options(p, CheckpointOptions)
    p.add_argument("--goal", action="append", default=[], help="a goal text (repeatable)")
    p.add_argument("--context-text", default="", help="with --goal: the context text (Graph2NL)")
    p.add_argument("--objects", default="", help="with --goal --constrained: comma-separated allowed argument words")
    # instead of --goal: the prepared samples (--data), each split's first --max-samples
    add_options(p, SampleOptions, only=("data", "splits", "max_samples"), defaults={"data": None})
    add_decoding_args(p)
    p.add_argument("--out", default=None, help="JSON lines file (default: stdout)")

    def run(args) -> int:
        import json

        from roblm.errors import UserError
        from roblm.planners.lm.generate import generate, generate_for
        from roblm.planners.lm.ensemble import load_models
        cfg = decoding_config(args)
        ensemble = list(args.ensemble)
        if not args.checkpoint:
            raise UserError("--checkpoint: a checkpoint folder from roblm train")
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
            rows = [r for rs in load_samples(args.data, tuple(args.splits), args.max_samples or None).values()
                    for r in rs]
            texts, seconds = generate_for(m, rows, col, cfg, domain_words(rows), training.get("instructions", "goal"))
            keys = [{"split": r["split"], "trial_id": r["trial_id"], "annotation": int(r["annotation"])} for r in rows]
        elif args.goal:
            allowed = frozenset(w.strip().lower() for w in args.objects.split(",") if w.strip())
            if args.constrained and not allowed:
                raise UserError("--constrained with --goal needs --objects")
            g = generate(m, [(goal, args.context_text) for goal in args.goal], cfg,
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
