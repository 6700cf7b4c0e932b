"""The one row schema of every run: a sample row per (sample, generated plan), whatever its kind, written whole."""
from __future__ import annotations

import traceback
from pathlib import Path

import pyarrow as pa
import pyarrow.parquet as pq

from roblm import storage

_STEP = pa.struct([("index", pa.int32()), ("action", pa.string()), ("args", pa.list_(pa.string())),
                   ("ok", pa.bool_()), ("reason", pa.string()), ("instance", pa.string()),
                   ("candidates", pa.int32()), ("low_actions", pa.int32()), ("pose", pa.list_(pa.float64())),
                   ("path", pa.list_(pa.float64()))])
_REPLAN = pa.struct([("step", pa.int32()), ("action", pa.string()), ("args", pa.list_(pa.string())),
                     ("reason", pa.string()), ("banned", pa.string()), ("plan", pa.string())])
_ACTION_OK = pa.list_(pa.struct([("action", pa.string()), ("ok", pa.bool_())]))
_TURN = pa.struct([("action", pa.string()), ("thought", pa.string()), ("read", pa.string()), ("ok", pa.bool_()),
                   ("reason", pa.string()), ("observation", pa.string()), ("candidates", pa.int32()),
                   ("goal_satisfied", pa.int32()), ("pose", pa.list_(pa.float64()))])
# Every sample row, whatever its kind (scored, unparseable, simulation error, planner time-out, missing
# trajectory), is written with every column: shards read as one table (results/README.md documents each).
SAMPLE_SCHEMA = pa.schema([
    ("split", pa.string()), ("trial_id", pa.string()), ("annotation", pa.int32()), ("sample", pa.int32()),
    ("task", pa.string()), ("task_type", pa.string()), ("floor_plan", pa.string()), ("source", pa.string()),
    ("planner", pa.string()), ("context", pa.string()), ("symbols", pa.bool_()), ("instructions", pa.string()),
    ("decoding", pa.string()), ("decoder", pa.string()), ("checkpoints", pa.int32()), ("constrained", pa.bool_()), ("use_ids", pa.bool_()), ("reach", pa.string()),
    ("goal_rules", pa.string()), ("select", pa.string()), ("greedy_first", pa.bool_()), ("candidates", pa.int32()), ("chosen_rank", pa.int32()),
    ("candidate_steps_ok", pa.list_(pa.int32())), ("chosen_feasible", pa.bool_()), ("select_seconds", pa.float64()),
    ("replan", pa.int32()), ("initial_plan", pa.string()), ("n_replans", pa.int32()), ("replans", pa.list_(_REPLAN)), ("replan_seconds", pa.float64()),
    ("goal", pa.string()),
    ("target_plan", pa.string()), ("generated", pa.string()), ("parsed_plan", pa.string()), ("parsed", pa.bool_()),
    ("args_in_scene", pa.bool_()), ("parse_errors", pa.list_(pa.string())), ("n_steps_pred", pa.int32()),
    ("n_steps_true", pa.int32()), ("action_acc", pa.bool_()), ("argument_acc", pa.bool_()), ("full_acc", pa.bool_()),
    ("step_acc", _ACTION_OK), ("simulated", pa.bool_()), ("success", pa.bool_()), ("success_other_rules", pa.bool_()),
    ("goal_satisfied", pa.int32()),
    ("goal_total", pa.int32()), ("goal_fraction", pa.float64()), ("sim_steps", pa.list_(_STEP)),
    ("steps_ok", pa.int32()), ("subtask", _ACTION_OK), ("failure_reason", pa.string()), ("low_actions", pa.int32()),
    ("expert_low_actions", pa.int32()), ("path_m", pa.float64()),
    ("failure_class", pa.string()), ("extra_steps", pa.int32()), ("missing_steps", pa.int32()),
    ("goal_at_start", pa.bool_()), ("start_pose", pa.list_(pa.float64())),
    ("candidates_tried", pa.int32()), ("gen_seconds", pa.float64()), ("sim_seconds", pa.float64()),
    ("shard_seconds", pa.float64()), ("fd_status", pa.string()), ("fd_message", pa.string()),
    ("fd_plan", pa.list_(pa.string())), ("validator_valid", pa.bool_()), ("validator_message", pa.string()),
    ("completion", pa.string()), ("answer_form", pa.string()), ("answer_errors", pa.list_(pa.string())),
    ("llm_backend", pa.string()), ("llm_model", pa.string()), ("prompt_template", pa.string()), ("shots", pa.int32()),
    ("prompt_tokens", pa.int64()), ("completion_tokens", pa.int64()), ("llm_seconds", pa.float64()),
    ("llm_retries", pa.int32()), ("llm_cache_hits", pa.int32()),
    ("loop", pa.string()), ("dialect", pa.string()), ("steps", pa.int32()), ("invalid_actions", pa.int32()),
    ("stop_reason", pa.string()), ("trace", pa.list_(_TURN)),
    ("error", pa.string()), ("error_kind", pa.string()), ("traceback", pa.string()),
    ("run_id", pa.string()), ("git_commit", pa.string()), ("config_hash", pa.string()), ("seed", pa.int64()),
])
PROMPTED = ("roblm", "llm")   # planners that read a context and instructions
METRIC_COLUMNS = ("parsed", "args_in_scene", "action_acc", "argument_acc", "full_acc", "success", "goal_fraction")


def base_row(r: dict, sample: int, cfg) -> dict:
    """The columns every row has from its sample and the run's configuration."""
    return {"split": r["split"], "trial_id": r["trial_id"], "annotation": int(r["annotation"]), "sample": sample,
            "task": r.get("task"), "task_type": r.get("task_type"), "floor_plan": r.get("floor_plan"),
            "source": r.get("source"), "planner": cfg.planner,
            "context": cfg.context if cfg.planner in PROMPTED else "", "symbols": cfg.symbols,
            "instructions": cfg.instructions if cfg.planner in PROMPTED else "",
            "decoding": cfg.decoding, "decoder": cfg.decoder,
            "checkpoints": (1 + len(cfg.ensemble)) if cfg.planner == "roblm" else 0, "constrained": cfg.constrained, "use_ids": cfg.use_ids, "reach": cfg.reach,
            "goal_rules": cfg.goal_rules, "select": cfg.select, "greedy_first": cfg.greedy_first, "replan": cfg.replan,
            "goal": r.get("goal"), "target_plan": r.get("plan"), "simulated": False, "error": None, "error_kind": None,
            "loop": cfg.loop, "dialect": cfg.dialect if cfg.loop == "step" else None}


def per_text(fields: dict, k: int) -> dict:
    """A sample's fields for its k-th plan: `per_text` lists (an answer's own columns) give their k-th value."""
    out = {c: v for c, v in fields.items() if c != "per_text"}
    for c, values in (fields.get("per_text") or {}).items():
        out[c] = values[k] if k < len(values) else None
    return out


def error_fields(e: BaseException, with_traceback: bool = True) -> dict:
    """A failed sample's columns: it stays a row (count in = count out), its error named."""
    return {"error": f"{type(e).__name__}: {e}", "error_kind": type(e).__name__, "success": False,
            "traceback": traceback.format_exc(limit=3) if with_traceback else None}


def sample_table(rows: list[dict]) -> pa.Table:
    """Rows as SAMPLE_SCHEMA: every column, missing values null; a column the schema lacks is an error."""
    extra = {k for r in rows for k in r} - set(SAMPLE_SCHEMA.names)
    if extra:
        raise ValueError(f"sample rows carry columns the schema lacks: {sorted(extra)}")
    return pa.Table.from_pylist([{k: r.get(k) for k in SAMPLE_SCHEMA.names} for r in rows], schema=SAMPLE_SCHEMA)


def write_atomic(table: pa.Table, path: str | Path) -> None:
    """A finished file is never half written (resume trusts that): a temporary file then rename, or one upload
    to a store."""
    sink = pa.BufferOutputStream()
    pq.write_table(table, sink)
    storage.write_bytes(path, sink.getvalue().to_pybytes())
