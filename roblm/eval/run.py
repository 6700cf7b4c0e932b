"""The evaluation core: planner → score → simulate → row, per shard of samples, into one run folder (its
preparation, a shard's work, its file, the run's finish). Every command runs it through the one executor
(roblm.eval.execute), here or on Ray (roblm.eval.ray_runner)."""
from __future__ import annotations

import json
import time
from collections import Counter
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from itertools import islice
from typing import Callable, Iterable, Iterator

import pandas as pd
import pyarrow as pa

from roblm import storage
from roblm.errors import UserError
from roblm.dataset.samples import World, context_column, load_samples
from roblm.eval.candidates import select
from roblm.eval.config import EvalConfig, git_commit, now, provenance
from roblm.eval.replan import replan
from roblm.eval.rows import base_row, error_fields, sample_table, write_atomic
from roblm.sim.failures import row_class
from roblm.eval.summary import action_counts, aggregate, run_values, scored, summarize, summary_rows
from roblm.eval.workers import kind_class, needs_world, peak_rss_mb, world_for
from roblm.planners import is_external, planner_class


@dataclass
class RunInfo:
    run_id: str
    out: Path | str                            # the run folder: a local Path, or a store's URI
    commit: str
    config_hash: str
    shards: "ShardQueue | list" = field(default_factory=list)   # (name, rows) still to run, in order
    kept: dict[str, list[dict]] = field(default_factory=dict)  # --retry-errors: a shard's rows kept, beside the rerun
    retried: int = 0                                           # --retry-errors: samples run again
    timings: dict[str, float] = field(default_factory=dict)   # seconds per phase: actors_s, shards_s
    metrics: pd.DataFrame | None = None                       # what `finish_run` wrote to metrics.parquet
    summary: dict = field(default_factory=dict)               # what `finish_run` wrote to summary.json
    provenance: dict = field(default_factory=dict)


def sample_contexts(cfg: EvalConfig) -> tuple[str, ...] | None:
    """The context columns a run's rows carry: a built-in planner's own context and the scene's object list
    (scoring reads it); a planner from outside gets them all (docs/planners.md)."""
    if is_external(cfg.planner) and cfg.loop == "plan":   # (an agent reads the episode, not the row)
        return None
    return tuple(c for c in ("context_scene_knowledge_words", context_column(cfg.context, cfg.symbols)) if c)


def plan_shards(cfg: EvalConfig, world: World | None = None) -> list[tuple[str, list[dict]]]:
    """Deterministic shards `<split>-<k>` of the samples (annotations, or trajectories with `per_trajectory`)."""
    if cfg.alfworld_data:   # ALFWorld's game files: a row per game
        from roblm.env.alfworld_files import game_rows
        samples = {s: game_rows(cfg.alfworld_data, s)[:cfg.max_samples or None] for s in cfg.splits}
        return [(f"{split}-{k // cfg.shard_size:04d}", rows[k:k + cfg.shard_size])
                for split, rows in samples.items() for k in range(0, len(rows), cfg.shard_size)]
    if cfg.per_trajectory and world is None:
        world = world_for(cfg)
    samples = load_samples(cfg.data, cfg.splits, cfg.max_samples or None, world if cfg.per_trajectory else None,
                           sample_contexts(cfg))
    if cfg.fd_validate and cfg.validate_per_type:
        # the (slow) validator checks the first N of each task type in load order: deterministic, every type
        seen: Counter = Counter()
        for s in cfg.splits:
            for r in samples.get(s, []):
                seen[r.get("task_type")] += 1
                r["validate"] = seen[r.get("task_type")] <= cfg.validate_per_type
    shards = []
    for split, rows in samples.items():
        for k in range(0, len(rows), cfg.shard_size):
            shards.append((f"{split or 'unknown'}-{k // cfg.shard_size:04d}", rows[k:k + cfg.shard_size]))
    return shards


def _streamed(cfg: EvalConfig) -> bool:
    """Shards read from the prepared data one at a time (not per trajectory, nor the validator's first N per type,
    which need every sample first)."""
    return bool(cfg.data) and not cfg.per_trajectory and not (cfg.fd_validate and cfg.validate_per_type)


def _split_file(cfg: EvalConfig, split: str):
    """A split's prepared Parquet file, open for streaming; a corrupt one is a user's error naming it."""
    return storage.parquet_file(Path(storage.local(cfg.data)) / f"{split}.parquet")


def shard_names(cfg: EvalConfig) -> list[str]:
    """plan_shards' names, in its order, from the splits' row counts (a streamed run: `_streamed`)."""
    names = []
    for split in cfg.splits:
        n = _split_file(cfg, split).metadata.num_rows
        n = min(n, cfg.max_samples) if cfg.max_samples else n
        names += [f"{split or 'unknown'}-{k:04d}" for k in range(-(-n // cfg.shard_size))]
    return names


def stream_shards(cfg: EvalConfig) -> Iterator[tuple[str, list[dict]]]:
    """plan_shards' shards of a streamed run (`_streamed`), one at a time: read from the prepared data as they are
    taken, so that no process holds a split's samples whole (`benchmarks/growth.py`)."""
    contexts = sample_contexts(cfg)
    for split in cfg.splits:
        f = _split_file(cfg, split)
        columns = [c for c in f.schema_arrow.names if contexts is None or not c.startswith("context_") or c in contexts]
        rows = (r for b in f.iter_batches(batch_size=cfg.shard_size, columns=columns) for r in b.to_pylist())
        rows = islice(rows, cfg.max_samples) if cfg.max_samples else rows
        k = 0
        while chunk := list(islice(rows, cfg.shard_size)):
            yield f"{split or 'unknown'}-{k:04d}", chunk
            k += 1


class ShardQueue:
    """The shards a run has to do, in order: their names known up front, their rows read from the data as they are
    taken (`stream_shards`); --retry-errors' shards hold the rows to run again (`extra`)."""

    def __init__(self, names: list[str], source: Callable[[], Iterable[tuple[str, list[dict]]]]):
        self.names, self.source, self.extra = list(names), source, {}

    def __len__(self) -> int:
        return len(self.names)

    def __iter__(self) -> Iterator[tuple[str, list[dict]]]:
        wanted = set(self.names)
        if not wanted:
            return
        for name, rows in self.source():
            if name in wanted:
                yield name, self.extra.get(name, rows)
                wanted.discard(name)
                if not wanted:
                    return

    def __eq__(self, other) -> bool:
        return list(self) == list(other) if isinstance(other, (list, ShardQueue)) else NotImplemented


def process_shard(rows: list[dict], cfg: EvalConfig, planner, sim, call=lambda f, *a: f(*a)) -> list[dict]:
    """A shard's work, written once for every path: `call(method, *args)` runs a worker's method here or on Ray.
    `planner` is None for planners that run inside the simulator worker (`inline`)."""
    t0 = time.perf_counter()
    bad = [r for r in rows if r.get("data_error")]
    live = [r for r in rows if not r.get("data_error")]
    out = []
    if live and cfg.loop == "step":
        from roblm.eval.loop import play
        out = call(sim.play_episodes, live) if planner is None else play(live, sim, planner, call)
    elif live:
        if planner is None:
            out = call(sim.plan_and_score, live)
        else:
            try:
                planned = call(planner.plan, live)
            except Exception as e:   # the planner failed on the batch: its samples become error rows
                out = [base_row(r, 0, cfg) | error_fields(e) for r in live]
            else:
                if cfg.select == "feasible":
                    try:
                        planned = select(live, planned, cfg, planner, sim, call)
                    except Exception as e:   # a batch of more candidates failed: its samples become error rows
                        planned = [replace(p, texts=[], fields=p.fields | error_fields(e)) for p in planned]
                if cfg.replan:
                    try:
                        planned = replan(live, planned, cfg, planner, sim, call)
                    except Exception as e:   # a continuation batch failed: its samples become error rows
                        planned = [replace(p, texts=[], fields=p.fields | error_fields(e)) for p in planned]
                out = call(sim.score, live, planned)
    out += [base_row(r, 0, cfg) | {"error": r["data_error"], "error_kind": "DataError", "success": False}
            for r in bad]
    for row in out:
        row["shard_seconds"] = time.perf_counter() - t0
        row["failure_class"] = row_class(row)
    return out


def write_shard(path: str | Path, rows: list[dict], info: RunInfo, cfg: EvalConfig) -> None:
    """A shard's rows written whole; with --retry-errors, beside the rows it kept, in sample order."""
    for r in rows:
        r.update(run_id=info.run_id, git_commit=info.commit, config_hash=info.config_hash, seed=cfg.seed)
    name = Path(str(path)).stem
    if name in info.kept:
        order = {k: i for i, k in enumerate(info.kept[name][0])}
        rows = sorted(info.kept[name][1] + rows, key=lambda r: (order.get(_key(r), len(order)), r["sample"]))
    write_atomic(sample_table(rows), path)


def _key(r: dict) -> tuple:
    return (r["split"], r["trial_id"], int(r["annotation"]))


def retry_errors(info: RunInfo, order: list[str], shards: Iterable[tuple[str, list[dict]]]) -> None:
    """Finished shards' samples with an error row run again (every row of such a sample: its other plans too);
    the rest of each shard's rows are kept as written. `order`: every shard's name; `shards`: every shard."""
    import pyarrow.parquet as pq
    todo = set(info.shards.names)
    for name, rows in shards:
        path = shard_path(info, name)
        if name in todo or not storage.is_file(path):
            continue
        written = pq.read_table(pa.BufferReader(storage.read_bytes(path))).to_pylist()
        bad = {_key(r) for r in written if r.get("error") is not None}
        if not bad:
            continue
        redo = [r for r in rows if _key(r) in bad]
        info.kept[name] = ([_key(r) for r in rows], [r for r in written if _key(r) not in bad])
        info.shards.extra[name] = redo
        info.retried += len(redo)
    todo |= set(info.shards.extra)
    info.shards.names = [n for n in order if n in todo]


def prepare_run(cfg: EvalConfig, out: str | Path, run_id: str | None, resume: bool, commit: str | None = None,
                world: World | None = None, retry: bool = False) -> RunInfo:
    """The run folder `<out>/<run_id>` (a local folder or a store's prefix, s3://...) with config.yaml; with
    resume, only shards without a finished file remain, and with `retry` (--retry-errors) the samples of
    finished shards that are error rows."""
    import yaml
    h = cfg.hash()
    run_id = run_id or f"{cfg.planner}-{h}"
    try:   # the run's folder stays inside --out whatever the id says (a planner's name can hold a ':' or '/')
        storage.check_name(run_id, "--run-id")
    except ValueError as e:
        raise UserError(str(e)) from None
    run_dir = storage.join(out, run_id)
    samples = storage.join(run_dir, "samples")
    if storage.is_file(storage.join(run_dir, "config.yaml")):   # (another job may be writing it: never taken over)
        old = yaml.safe_load(storage.read_bytes(storage.join(run_dir, "config.yaml")))
        if old.get("config_hash") != h:
            raise UserError(f"{run_dir} holds a run with another configuration ({old.get('config_hash')} != {h}: "
                             f"other settings, checkpoint weights or data); choose another run folder (--out, --run-id)")
        if not resume and storage.list_names(samples, ".parquet"):
            raise UserError(f"{run_dir} already has results: pass --resume to finish it, or choose another run folder")
    # the shards before anything is written: a split that cannot be read, or holds no samples, leaves no folder
    if _streamed(cfg):
        names, source = shard_names(cfg), lambda: stream_shards(cfg)
    else:   # every sample is needed first (per trajectory, the validator's first N per type): cut once
        cut = plan_shards(cfg, world)
        names, source = [n for n, _ in cut], lambda: iter(cut)
    empty = [s for s in cfg.splits if not any(n.rsplit("-", 1)[0] == s for n in names)]
    if empty:
        where = cfg.alfworld_data or cfg.data or cfg.alfred
        raise UserError(f"--splits {','.join(empty)}: no samples of {', '.join(empty)} in {where}"
                        + (f" (--max-samples {cfg.max_samples})" if cfg.max_samples else ""))
    storage.make_dirs(samples)
    info = RunInfo(run_id, run_dir, commit or git_commit(), h, provenance=provenance())
    storage.write_bytes(storage.join(run_dir, "config.yaml"), yaml.safe_dump(
        {"run_id": run_id, "config_hash": h, "git_commit": info.commit, "shards": names,
         "config": json.loads(json.dumps(asdict(cfg)))}, sort_keys=True).encode())
    done = {n.removesuffix(".parquet") for n in storage.list_names(samples, ".parquet")}
    info.shards = ShardQueue([n for n in names if n not in done], source)
    if retry:
        retry_errors(info, names, source())
    return info


def shard_path(info: RunInfo, name: str):
    return storage.join(info.out, "samples", f"{name}.parquet")


def finish_run(info: RunInfo, cfg: EvalConfig) -> dict:
    """metrics.parquet and summary.json from every sample row of the run folder (all attempts), and the attempt's
    provenance appended to runs.jsonl."""
    # the columns aggregation reads, and step accuracy counted shard by shard: no process holds every row whole
    t0, kind = time.perf_counter(), kind_class(cfg)
    # scored once, in place (the table is this function's), read by every figure below
    df = scored(summary_rows(info.out, kind.summary_columns), copy=False)
    info.metrics = aggregate(df, run_values(info.out))
    write_atomic(pa.Table.from_pandas(info.metrics, preserve_index=False), storage.join(info.out, "metrics.parquet"))
    figures = {**summarize(df, info.metrics, action_counts(info.out)), **kind.summarize(df, cfg)}
    del df
    info.timings["finish_s"] = round(time.perf_counter() - t0, 2)
    if "peak_rss_mb" in info.timings:   # the driver's figure with its aggregation counted
        info.timings["peak_rss_mb"]["driver"] = peak_rss_mb()
    prov = info.provenance | {"end": now(), "shards_run": len(info.shards), "retried_samples": info.retried,
                              "timings": info.timings}
    summary = {"run_id": info.run_id, "run_dir": str(info.out), "planner": cfg.planner, "config_hash": info.config_hash,
               "reach": cfg.reach, **figures, "provenance": prov}
    storage.write_bytes(storage.join(info.out, "summary.json"), json.dumps(summary, indent=2, default=str).encode())
    runs = storage.join(info.out, "runs.jsonl")   # one line per attempt (rewritten whole: stores cannot append)
    before = storage.read_bytes(runs) if storage.is_file(runs) else b""
    storage.write_bytes(runs, before + (json.dumps(prov, default=str) + "\n").encode())
    info.summary = summary
    return summary
