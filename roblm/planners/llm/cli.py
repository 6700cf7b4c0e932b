"""`roblm prompts`: one JSON line per sample with the prompt the `llm` planner would send, so that any model
anywhere can answer it and its answers come back through `--planner file`."""
from __future__ import annotations

import json
from pathlib import Path
from types import SimpleNamespace

from roblm.dataset.options import ReadOptions, SampleOptions
from roblm.options import add_options, pick
from roblm.planners.llm.options import LLMOptions


def register_prompts(sub) -> None:
    p = sub.add_parser("prompts", help="write the llm planner's prompt per sample (JSONL), to answer anywhere and "
                                       "score with --planner file")
    add_options(p, SampleOptions, only=("data", "splits", "max_samples"))
    # the llm planner's own options, as it reads them (fewshot by default: a prompt to answer anywhere)
    add_options(p, LLMOptions, only=("prompt_template", "shots", "llm_api", "answer_format"),
                defaults={"prompt_template": "fewshot"})
    add_options(p, ReadOptions)
    p.add_argument("--out", required=True, help="the JSONL file to write")

    def run(args) -> int:
        from roblm.dataset.samples import load_samples
        from roblm.errors import UserError
        from roblm.planners.llm.options import TEMPLATES
        from roblm.planners.llm.prompts import PromptBuilder, read_template
        splits = tuple(args.splits)
        read = ReadOptions(**pick(ReadOptions, args))
        read.read_defaults()
        data = Path(args.data)
        try:
            missing = [s for s in splits if not (data / f"{s}.parquet").is_file()]
            if missing:
                raise ValueError(f"--data: {data}/{missing[0]}.parquet not found (run roblm prepare, or check --splits)")
            if args.prompt_template not in TEMPLATES:
                read_template(args.prompt_template)
            if args.prompt_template != "roblm" and args.shots:
                if "train" in splits:
                    raise ValueError(f"--shots {args.shots}: the examples come from the train split, which is asked for")
                if not (data / "train.parquet").is_file():
                    raise ValueError(f"--shots {args.shots}: {data}/train.parquet (the examples' split) not found")
        except ValueError as e:
            raise UserError(str(e)) from e
        cfg = SimpleNamespace(data=str(data.resolve()), context=read.context, symbols=read.symbols,
                              instructions=read.instructions)
        builder = PromptBuilder(cfg, args.prompt_template, args.shots, args.llm_api, args.answer_format)
        template = args.prompt_template if args.prompt_template in TEMPLATES else Path(args.prompt_template).name
        shots = 0 if args.prompt_template == "roblm" else args.shots
        n = 0
        Path(args.out).parent.mkdir(parents=True, exist_ok=True)
        tmp = Path(f"{args.out}.tmp")
        with open(tmp, "w") as f:
            for split, rows in load_samples(str(data), splits, args.max_samples or None).items():
                for r in rows:
                    line = {"split": split, "trial_id": r["trial_id"], "annotation": int(r["annotation"]),
                            "key": f"{split}/{r['trial_id']}/{int(r['annotation'])}", "template": template,
                            "shots": shots, **prompt_fields(builder.build(r))}
                    f.write(json.dumps(line) + "\n")
                    n += 1
        tmp.replace(args.out)
        print(json.dumps({"out": str(args.out), "prompts": n, "template": template, "shots": shots,
                          "api": builder.api}))
        return 0
    p.set_defaults(func=run)


def prompt_fields(prompt) -> dict:
    """A prompt as a line's fields: `api` and `prompt` (completions) or `messages` (chat), as the planner sends it."""
    return {"api": prompt.api, **prompt.body()}
