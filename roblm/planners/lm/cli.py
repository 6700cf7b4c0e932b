"""`roblm train` and `roblm generate`: their options, without importing torch until a command runs."""
from __future__ import annotations

import json
import sys
from pathlib import Path

from roblm.options import add_options, pick
from roblm.planners.lm.options import ENSEMBLE_HELP, TrainOptions, add_decoding_args, decoding_config


def register_train(sub) -> None:
    p = sub.add_parser("train", help="train a RobLM checkpoint on a prepared dataset")
    add_options(p, TrainOptions)
    p.add_argument("--no-progress", action="store_true")

    def run(args) -> int:
        from roblm.planners.lm.train import train
        r = train(TrainOptions(**pick(TrainOptions, args), progress=not args.no_progress))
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
