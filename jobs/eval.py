"""Distributed evaluation: `ray job submit --working-dir . -- python jobs/eval.py ...` (or plain `python jobs/eval.py`)."""
from __future__ import annotations

import argparse
import json
import os
import sys
import time
from dataclasses import dataclass, field, fields
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # the working dir Ray ships holds roblm/


def opt(default, help_text, **kw):
    return field(default=default, metadata={"help": help_text, **kw})


@dataclass
class EvalOptions:
    data: str = opt(os.environ.get("ROBLM_DATA", "results/demo/data"), "output folder of `roblm prepare`")
    alfred: str = opt(os.environ.get("ROBLM_ALFRED", "../shared/alfred"), "ALFRED json folder or archive")
    layouts: str = opt(os.environ.get("ROBLM_LAYOUTS", ""), "layouts folder (default: <alfred>/layouts)")
    splits: str = opt("valid_seen,valid_unseen", "comma-separated splits")
    planner: str = opt("roblm", "roblm (needs --checkpoint), fd (Fast Downward) or expert (ground truth)",
                       choices=("roblm", "fd", "expert"))
    checkpoint: str = opt("", "RobLM checkpoint folder")
    context: str = opt("", "context mode: none, scene_knowledge, scene_graph, full (default: the checkpoint's "
                       "training setting; none for fd and expert)",
                       choices=("", "none", "scene_knowledge", "scene_graph", "full"))
    symbols: bool = opt(False, "context as 3-letter relation symbols (the checkpoint's training setting is used too)")
    force_context: bool = opt(False, "allow --context/--symbols other than the checkpoint was trained with")
    decoding: str = opt("greedy", "greedy, sample or beam", choices=("greedy", "sample", "beam"))
    num_samples: int = opt(1, "sample: plans per goal")
    constrained: bool = opt(False, "grammar- and scene-constrained decoding")
    candidate_cap: int = opt(32, "most grounding candidates tried per step")
    fd_time_limit: float = opt(30.0, "Fast Downward: seconds per problem")
    simulator: str = opt("symbolic", "simulator backend: symbolic (embedded) or thor (AI2-THOR, needs ai2thor)",
                         choices=("symbolic", "thor"))
    reach: str = opt("visible", "what the simulated agent can act on: visible (in the camera's view within 1.5 m, "
                     "as in AI2-THOR) or location (ALFRED's PDDL: what it went to and what lies there)",
                     choices=("visible", "location"))
    thor_platform: str = opt("auto", "thor: auto (CloudRendering with a GPU, else Linux64 on $DISPLAY), "
                             "CloudRendering or Linux64")
    thor_x_display: str = opt("", "thor: X display for Linux64, e.g. :0")
    thor_navigation: str = opt("teleport", "thor: teleport (one TeleportFull per GotoLocation) or steps "
                               "(the A* MoveAhead/Rotate/Look actions)")
    thor_api: str = opt("5", "thor: action API, 5 (ai2thor 5.x) or 2.1 (ALFRED's THOR build)")
    thor_local_executable: str = opt("", "thor: path of a local Unity build (offline machines)")
    thor_controller: str = opt("ai2thor", "thor: ai2thor (real Controller) or standin (THOR's formats over the "
                               "symbolic scene, for dry runs)")
    thor_gpus: float = opt(0.0, "thor: GPUs per simulator actor")
    thor_memory_gb: float = opt(4.0, "thor: memory per simulator actor (GiB, a Ray resource)")
    shard_size: int = opt(64, "annotations per shard (one Ray task each)")
    generation_actors: int = opt(1, "generation actors (each loads the model once)")
    simulator_actors: int = opt(1, "simulator actors (each caches trajectories and scenes)")
    gpus_per_actor: float = opt(1.0, "GPUs per generation actor, used where the cluster has GPUs")
    max_samples: int = opt(0, "only the first N annotations of each split (0: all)")
    seed: int = opt(0, "seed for sampling")
    out: str = opt(os.environ.get("ROBLM_RESULTS", "results"), "results folder; the run goes to <out>/<run-id>/")
    run_id: str = opt("", "run name (default: <planner>-<config hash>)")
    resume: bool = opt(False, "finish an interrupted run: finished shards are kept, only missing ones run")
    local: bool = opt(False, "no Ray: the same per-shard work in this process")
    ray_num_cpus: int = opt(0, "CPUs of the Ray instance this job starts when RAY_ADDRESS is unset (0: all cores)")
    git_commit: str = opt("", "commit to record (default: ROBLM_GIT_COMMIT or git rev-parse HEAD)")
    max_error_rate: float = opt(0.01, "exit non-zero when more than this share of rows are errors (after writing them)")

    def __post_init__(self):
        """Checks that need no Ray and no model: a bad option stops the job before any work starts."""
        # a job submitted to Ray runs in a copy of the working dir: relative paths must be resolved here
        self.data, self.alfred = _abs(self.data, "--data"), _abs(self.alfred, "--alfred")
        self.layouts = _abs(self.layouts or os.path.join(self.alfred, "layouts"), "--layouts")
        for split in self.splits.split(","):
            if not (Path(self.data) / f"{split}.parquet").is_file():
                raise OptionError(f"--data: {self.data}/{split}.parquet not found (run roblm prepare, or check --splits)")
        if self.planner == "roblm":
            if not self.checkpoint:
                raise OptionError("--planner roblm needs --checkpoint")
            self.checkpoint = _abs(self.checkpoint, "--checkpoint")
            if not (Path(self.checkpoint) / "model.safetensors").is_file():
                raise OptionError(f"--checkpoint: {self.checkpoint} holds no model.safetensors")
            trained = _training(self.checkpoint)
            want = (trained.get("context", "none"), bool(trained.get("symbols", False)))
            got = (self.context, self.symbols) if self.context else want   # unset: as the checkpoint was trained
            if got != want and not self.force_context:
                raise OptionError(f"--context {got[0]} --symbols={got[1]}: the checkpoint was trained with context "
                                  f"{want[0]}, symbols={want[1]} (pass --force-context to evaluate it so anyway)")
            self.context, self.symbols = got
        else:
            self.context = self.context or "none"
        if not 0 <= self.max_error_rate <= 1:
            raise OptionError(f"--max-error-rate {self.max_error_rate}: a share between 0 and 1")
        for name in ("shard_size", "generation_actors", "simulator_actors", "num_samples", "candidate_cap"):
            if getattr(self, name) < 1:
                raise OptionError(f"--{name.replace('_', '-')} {getattr(self, name)}: at least 1")


class OptionError(ValueError):
    """A bad option: the job exits 2 naming it, before Ray starts."""


def _abs(path: str, option: str) -> str:
    p = Path(path).expanduser().resolve()
    if not p.exists():
        raise OptionError(f"{option}: {path} not found (resolved to {p})")
    return str(p)


def _training(checkpoint: str) -> dict:
    f = Path(checkpoint) / "roblm_training.json"
    return json.loads(f.read_text()) if f.is_file() else {}


def parse(argv=None) -> EvalOptions:
    ap = argparse.ArgumentParser(description=__doc__)
    for f in fields(EvalOptions):
        name = "--" + f.name.replace("_", "-")
        if f.type in ("bool", bool):
            ap.add_argument(name, action="store_true", help=f.metadata["help"])
        else:
            typ = {"int": int, "float": float}.get(str(f.type), str)
            h = f.metadata["help"]
            ap.add_argument(name, type=typ, default=f.default, choices=f.metadata.get("choices"),
                            help=h if "default" in h else f"{h} (default: {f.default})")
    args = ap.parse_args(argv)
    try:
        return EvalOptions(**vars(args))
    except OptionError as e:
        ap.error(str(e))   # exit 2, before Ray starts


def thor_options(o: EvalOptions) -> dict:
    """The ThorOptions fields the command line sets (the rest keep their defaults)."""
    t = {"platform": o.thor_platform, "navigation": o.thor_navigation, "api": o.thor_api,
         "controller": o.thor_controller}
    if o.thor_x_display:
        t["x_display"] = o.thor_x_display
    if o.thor_local_executable:
        t["local_executable_path"] = o.thor_local_executable
    return t


def main(argv=None) -> int:
    from roblm.distributed import EvalConfig, RayPlan, run_local, run_ray
    o = parse(argv)
    cfg = EvalConfig(data=o.data, alfred=o.alfred, layouts=o.layouts,
                     planner=o.planner, checkpoint=o.checkpoint or None, splits=tuple(o.splits.split(",")),
                     context=o.context, symbols=o.symbols, decoding=o.decoding, num_samples=o.num_samples,
                     constrained=o.constrained, candidate_cap=o.candidate_cap, fd_time_limit=o.fd_time_limit,
                     seed=o.seed, shard_size=o.shard_size, max_samples=o.max_samples or None,
                     simulator=o.simulator, reach=o.reach, thor=thor_options(o) if o.simulator == "thor" else {})
    t0 = time.perf_counter()
    try:
        if o.local:
            info = run_local(cfg, o.out, o.run_id or None, o.resume)
        else:
            import ray
            address = os.environ.get("RAY_ADDRESS")
            t_init = time.perf_counter()
            ray.init(address=address, include_dashboard=False, log_to_driver=False,
                     num_cpus=None if address or not o.ray_num_cpus else o.ray_num_cpus)
            ray_init_s = time.perf_counter() - t_init
            plan = RayPlan(o.generation_actors, o.simulator_actors, o.gpus_per_actor, thor_gpus=o.thor_gpus,
                           thor_memory_gb=o.thor_memory_gb)
            info = run_ray(cfg, o.out, o.run_id or None, o.resume, plan, commit=o.git_commit or None)
            info.timings = {"ray_init_s": round(ray_init_s, 2), **info.timings}
    except (RuntimeError, ValueError) as e:   # ThorUnavailable, a config clash: the cause, not a traceback
        sys.exit(f"jobs/eval.py: {e}")
    m = info.metrics
    seconds = time.perf_counter() - t0
    n = int(m["n"].sum()) if len(m) else 0
    summary = {"run_id": info.run_id, "run_dir": str(info.out), "rows": n, "seconds": round(seconds, 1),
               "rows_per_s": round(n / seconds, 2) if seconds else None, "shards_run": len(info.shards),
               "timings": info.timings}
    if len(m):
        for split, g in m.groupby("split"):
            summary[split] = {k: round(float(g[k].mean()), 4) for k in ("action_acc", "argument_acc", "full_acc",
                                                                       "success", "goal_fraction")}
    errors = int(m["errors"].sum()) if len(m) else 0
    summary["errors"] = errors
    (info.out / "summary.json").write_text(json.dumps(summary, indent=2))
    print(json.dumps(summary, indent=2))
    if n and errors / n > o.max_error_rate:
        print(f"jobs/eval.py: {errors} of {n} rows are errors (more than --max-error-rate {o.max_error_rate}); "
              f"see the error column of {info.out}/samples", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
