"""The `roblm` command: data fetch, prepare, simulate, check-simulator, baseline, train, generate, evaluate, prompts,
report, compare.

Each subcommand's module is imported only to register its options; none of them imports torch before it runs
(`roblm --help`, `roblm report` and `roblm data fetch` load no torch)."""
from __future__ import annotations

import argparse
import json
import os
import sys



def _common(p: argparse.ArgumentParser, every_split: bool = False) -> None:
    """Where ALFRED's files are and which splits (every split for `every_split`), the summary file, progress."""
    from roblm.dataset.options import ALL_SPLITS, SampleOptions
    from roblm.options import add_options, add_progress_flag, add_summary_flag
    add_options(p, SampleOptions, only=("alfred", "layouts", "object_types", "splits"),
                defaults={"splits": ALL_SPLITS} if every_split else None)
    add_summary_flag(p)
    add_progress_flag(p)


def _locations(args: argparse.Namespace) -> tuple[str, str]:
    from roblm.errors import UserError
    if not args.alfred:
        raise UserError("no data location: pass --alfred or set ROBLM_ALFRED")
    if not os.path.exists(args.alfred):
        raise UserError(f"--alfred {args.alfred}: not found")
    layouts = args.layouts or os.path.join(args.alfred, "layouts")
    if not os.path.isdir(layouts):
        raise UserError(f"layouts folder {layouts!r} not found: pass --layouts or set ROBLM_LAYOUTS")
    return args.alfred, layouts


def cmd_fetch(args: argparse.Namespace) -> int:
    from roblm.alfred.fetch import fetch
    r = fetch(args.dest, args.json_url, args.layouts_url, args.sha256, progress=not args.no_progress)
    print(json.dumps({"json_root": str(r.json_root), "layouts": str(r.layouts), "files": r.files, "sha256": r.sha256}))
    return 0


def cmd_prepare(args: argparse.Namespace) -> int:
    from roblm.dataset.prepare import PrepareOptions, prepare
    alfred, layouts = _locations(args)
    s = prepare(PrepareOptions(alfred, layouts, args.out, args.object_types, tuple(args.splits),
                               args.summary_json, not args.no_progress, args.alfworld_data or ""))
    brief = {k: s[k] for k in ("rows", "skipped", "skipped_by_reason", "alfworld_states", "seconds") if k in s}
    brief["containment_agreement"] = {k: v["agreement"] for k, v in s["containment_leave_one_out"].items()}
    committed = _committed_containment()
    if committed:   # the figure a checkout last measured on the whole archive, beside it: a regression shows at once
        brief["containment_agreement_committed"] = committed
    print(json.dumps(brief, indent=2))
    return 0


def _committed_containment() -> dict | None:
    """benchmarks/results/prepare.json's leave-one-out containment (the whole archive, `benchmarks/prepare_bench.py`)
    and its commit, in a source checkout; None elsewhere."""
    from pathlib import Path
    f = Path(__file__).resolve().parents[1] / "benchmarks" / "results" / "prepare.json"
    try:
        d = json.loads(f.read_text())
        return {**d["containment_agreement"], "commit": d.get("machine", {}).get("commit"), "input": d.get("archive")}
    except (OSError, ValueError, KeyError, AttributeError):
        return None


def build_parser() -> argparse.ArgumentParser:
    """Every roblm command's parser."""
    from roblm.alfred import fetch as fetch_mod
    from roblm.eval import commands, compare, report
    from roblm.planners.llm import cli as llm_cli
    from roblm.planners.lm import cli as lm_cli
    from roblm.sim import check_simulator
    from roblm.eval.config import version_string
    from roblm.dataset.options import SampleOptions
    from roblm.options import add_manners, add_options, add_progress_flag
    ap = argparse.ArgumentParser(prog="roblm", description="RobLM: GPT-2 robot task planning on ALFRED")
    ap.add_argument("--version", action="version", version=version_string())
    add_manners(ap, top=True)
    sub = ap.add_subparsers(dest="command", required=True)

    data = sub.add_parser("data", help="data management").add_subparsers(dest="data_command", required=True)
    f = data.add_parser("fetch", help="download the ALFRED json archive and layouts, check and unpack them")
    f.add_argument("--dest", required=True, help="folder to put json_2.1.0/ and layouts/ in")
    f.add_argument("--json-url", default=fetch_mod.ALFRED_JSON_TAR_URL, help="trajectory archive URL (file:// works)")
    f.add_argument("--layouts-url", default=fetch_mod.LAYOUTS_URL, help="layouts archive URL (zip or tar)")
    f.add_argument("--sha256", default=None, help="expected sha256 of the trajectory archive")
    add_progress_flag(f)
    add_manners(f, top=False)
    f.set_defaults(func=cmd_fetch)

    p = sub.add_parser("prepare", help="build the RobLM dataset: <out>/<split>.parquet")
    _common(p, every_split=True)
    p.add_argument("--out", required=True, help="output folder")
    add_options(p, SampleOptions, only=("alfworld_data",))
    p.set_defaults(func=cmd_prepare)

    commands.register_simulate(sub, _common)
    check_simulator.register_cli(sub, _common, _locations)
    commands.register_baseline(sub, _common)
    lm_cli.register_train(sub)
    lm_cli.register_generate(sub)
    commands.register_evaluate(sub, _common)
    llm_cli.register_prompts(sub)
    report.register_cli(sub)
    compare.register_cli(sub)
    for name, p in sub.choices.items():
        if name != "data":
            add_manners(p, top=False)
    return ap


def main(argv: list[str] | None = None, prog: str | None = None) -> int:
    """The roblm command; `prog` names it in messages where another entry point runs it (jobs/train.py)."""
    from roblm.errors import run_command
    from roblm.progress import setup_logging
    args = build_parser().parse_args(argv)
    setup_logging(args.verbosity)
    prog = prog or f"roblm {args.command}" + (f" {args.data_command}" if args.command == "data" else "")
    return run_command(prog, lambda: args.func(args), args.debug)


if __name__ == "__main__":
    sys.exit(main())
