"""The `roblm` command: data fetch, prepare, simulate, check-simulator, baseline, train, generate, evaluate, prompts,
report, compare.

Each subcommand's module is imported only to register its options; none of them imports torch before it runs
(`roblm --help`, `roblm report` and `roblm data fetch` load no torch)."""
from __future__ import annotations

import argparse
import json
import os
import sys



def _common(p: argparse.ArgumentParser) -> None:
    p.add_argument("--alfred", default=os.environ.get("ROBLM_ALFRED"),
                   help="folder holding json_2.1.0/ or json_2.1.0.tar.xz (env ROBLM_ALFRED)")
    p.add_argument("--layouts", default=os.environ.get("ROBLM_LAYOUTS"),
                   help="folder of FloorPlanN-layout.npy/-openable.json/-objects.json (env ROBLM_LAYOUTS; "
                        "default: <alfred>/layouts)")
    p.add_argument("--object-types", default="", help="ai2thor_object_types.csv (default: beside the layouts)")
    p.add_argument("--splits", default="train,valid_seen,valid_unseen", help="comma-separated splits")
    p.add_argument("--summary-json", default=None, help="write the run's summary here as JSON")
    p.add_argument("--no-progress", action="store_true", help="no progress bars")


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


def _manners(p: argparse.ArgumentParser, top: bool = False) -> None:
    """-q, -v and --debug, before or after the subcommand (a subcommand's own copy never resets the main one's)."""
    d = (lambda v: v) if top else (lambda v: argparse.SUPPRESS)
    p.add_argument("-q", "--quiet", action="store_const", const=-1, dest="verbosity", default=d(0),
                   help="warnings only")
    p.add_argument("-v", "--verbose", action="store_const", const=1, dest="verbosity", default=d(0),
                   help="debug messages")
    p.add_argument("--debug", action="store_true", default=d(False),
                   help="show the traceback of a user's error too (a bug always shows its own)")


def cmd_fetch(args: argparse.Namespace) -> int:
    from roblm.alfred.fetch import fetch
    r = fetch(args.dest, args.json_url, args.layouts_url, args.sha256, progress=not args.no_progress)
    print(json.dumps({"json_root": str(r.json_root), "layouts": str(r.layouts), "files": r.files, "sha256": r.sha256}))
    return 0


def cmd_prepare(args: argparse.Namespace) -> int:
    from roblm.dataset.prepare import PrepareOptions, prepare
    alfred, layouts = _locations(args)
    s = prepare(PrepareOptions(alfred, layouts, args.out, args.object_types, tuple(args.splits.split(",")),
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
    ap = argparse.ArgumentParser(prog="roblm", description="RobLM: GPT-2 robot task planning on ALFRED")
    ap.add_argument("--version", action="version", version=version_string())
    _manners(ap, top=True)
    sub = ap.add_subparsers(dest="command", required=True)

    data = sub.add_parser("data", help="data management").add_subparsers(dest="data_command", required=True)
    f = data.add_parser("fetch", help="download the ALFRED json archive and layouts, check and unpack them")
    f.add_argument("--dest", required=True, help="folder to put json_2.1.0/ and layouts/ in")
    f.add_argument("--json-url", default=fetch_mod.ALFRED_JSON_TAR_URL, help="trajectory archive URL (file:// works)")
    f.add_argument("--layouts-url", default=fetch_mod.LAYOUTS_URL, help="layouts archive URL (zip or tar)")
    f.add_argument("--sha256", default=None, help="expected sha256 of the trajectory archive")
    f.add_argument("--no-progress", action="store_true", help="no progress bars")
    _manners(f)
    f.set_defaults(func=cmd_fetch)

    p = sub.add_parser("prepare", help="build the RobLM dataset: <out>/<split>.parquet")
    _common(p)
    p.add_argument("--out", required=True, help="output folder")
    p.add_argument("--alfworld-data", default=None, metavar="DIR",
                   help="ALFWorld's data (json_2.1.1/ below it): each trial's initial_state.pddl, THOR's metadata, "
                        "gives the floor plan's receptacles and where objects lie in the scenes of its other trials")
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
            _manners(p)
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
