"""One aggregation of a run's sample rows, with one rule: an error row counts as a failure in every mean (its
accuracies, parse, success and goal fraction are 0), and every group says how many error rows it had."""
from __future__ import annotations

from collections import Counter, defaultdict
from pathlib import Path

import numpy as np
import pandas as pd

from roblm import storage
from roblm.errors import MissingInput
from roblm.eval.rows import METRIC_COLUMNS
from roblm.sim.failures import FAILURE_CLASSES

FAILURES_LISTED = 200
RUN_COLUMNS = ("run_id", "git_commit", "config_hash", "seed", "context", "symbols", "instructions", "decoding",
               "decoder", "checkpoints", "constrained", "use_ids", "reach", "goal_rules")


# What a run's aggregation reads of its rows: the keys, metrics and classes, never the plans, steps or tracebacks,
# so that a run's summary costs a few numbers and shared strings per row (benchmarks/growth.py: 100k rows);
# step accuracy per action is counted shard by shard (action_counts).
# (RUN_COLUMNS, the same in every row, are read from one row: run_values)
SUMMARY_COLUMNS = ("split", "trial_id", "annotation", "sample", "task", "task_type", "planner", *METRIC_COLUMNS,
                   "gen_seconds", "error", "error_kind", "failure_reason", "failure_class", "goal_at_start", "replan",
                   "n_replans", "success_other_rules", "loop", "dialect", "steps", "invalid_actions")
PLAN_METRICS = ("parsed", "action_acc", "argument_acc", "full_acc")   # against the expert's plan
ACTION_COLUMNS = ("step_acc", "subtask")


def _shard_names(run_dir) -> tuple[str, list[str]]:
    samples = storage.join(run_dir, "samples")
    names = sorted(storage.list_names(samples, ".parquet"))
    if not names:
        raise MissingInput(f"{run_dir}: no samples/*.parquet (not a roblm run folder?)")
    return samples, names


def _shard_table(samples, name: str, columns: list[str] | None):
    """One shard file's columns (those of `columns` it has) as an Arrow table; a corrupt file said naming it."""
    f = storage.parquet_file(storage.join(samples, name))
    return f.read(columns=[c for c in columns if c in f.schema_arrow.names] if columns is not None else None)


def read_samples(run_dir: str | Path, columns: list[str] | tuple | None = None) -> pd.DataFrame:
    """A run's sample rows as one table (the rows of `pandas.read_parquet(<run>/samples)`); `columns`: only those.
    Read one shard file at a time: a dataset reader holds every file's buffers at once (100k rows: +120 MiB)."""
    import pyarrow as pa
    samples, names = _shard_names(run_dir)
    columns = list(columns) if columns is not None else None
    # a column missing from a shard (or all null there) is filled with nulls of the other shards' type
    t = pa.concat_tables([_shard_table(samples, n, columns) for n in names], promote_options="permissive")
    return t.select([c for c in columns if c in t.column_names]).to_pandas() if columns is not None else t.to_pandas()


def summary_rows(run_dir: str | Path, extra: tuple = ()) -> pd.DataFrame:
    """The columns a run's aggregation reads (SUMMARY_COLUMNS and `extra`), those its shards have."""
    return read_samples(run_dir, list(dict.fromkeys((*SUMMARY_COLUMNS, *extra))))


def run_values(run_dir: str | Path) -> dict:
    """RUN_COLUMNS (settings, commit, hash: the same in every row of a run) from its first row."""
    samples, names = _shard_names(run_dir)
    t = _shard_table(samples, names[0], list(RUN_COLUMNS))
    return {c: (t[c][0].as_py() if c in t.column_names and t.num_rows else None) for c in RUN_COLUMNS}


def action_counts(run_dir: str | Path) -> dict:
    """Per split, for step_acc and subtask: action -> [right, all], counted one shard at a time."""
    import pyarrow as pa
    import pyarrow.compute as pc
    samples, names = _shard_names(run_dir)
    out: dict = defaultdict(lambda: {c: defaultdict(lambda: [0, 0]) for c in ACTION_COLUMNS})
    for n in names:
        t = _shard_table(samples, n, ["split", *ACTION_COLUMNS])
        for col in ACTION_COLUMNS:
            lists = t[col].combine_chunks()
            flat = pc.list_flatten(lists)
            if not len(flat):
                continue
            per = pa.table({"split": pc.take(t["split"], pc.list_parent_indices(lists)),
                            "action": pc.struct_field(flat, "action"),
                            "ok": pc.cast(pc.struct_field(flat, "ok"), pa.int64())})
            for r in per.group_by(["split", "action"]).aggregate([("ok", "sum"), ("ok", "count", pc.CountOptions(mode="all"))]).to_pylist():
                acc = out[r["split"]][col][r["action"]]
                acc[0] += r["ok_sum"] or 0
                acc[1] += r["ok_count"]
    return out


def scored(df: pd.DataFrame, copy: bool = True) -> pd.DataFrame:
    """The metric columns as floats under the rule: 0 in error rows. Where a figure does not exist (nothing
    simulated, no scene context to check arguments against) it stays NaN, so it is left out, not counted as 0. A
    table already scored (with is_error) is returned as it is; `copy=False` scores the table itself."""
    if "is_error" in df.columns:
        return df
    df = df.copy() if copy else df
    df["is_error"] = df["error"].notna()
    # an agent's commands in ALFWorld's dialect are no plan in the grammar: no plan figure applies to its rows, in
    # error rows neither (null, never 0.0)
    no_plan = ((df["loop"] == "step") & (df["dialect"] == "alfworld")) if {"loop", "dialect"} <= set(df.columns) \
        else pd.Series(False, index=df.index)
    for c in METRIC_COLUMNS:
        v = df[c].astype("float64").where(~df["is_error"], 0.0)
        v = v if c in ("success", "goal_fraction", "args_in_scene") else v.fillna(0.0)
        df[c] = v.where(~no_plan) if c in PLAN_METRICS else v
    return df


BOOTSTRAP = ("full_acc", "action_acc", "argument_acc", "success")   # full_acc: the plan's exact match
RESAMPLES, SEED = 1000, 0


RESAMPLE_CELLS = 1 << 20   # draws held at once (8 MiB): a run of 100k rows is resampled in chunks


def bootstrap_means(v: np.ndarray, rng: np.random.Generator, resamples: int = RESAMPLES) -> np.ndarray:
    """`resamples` (even) bootstrap means of `v` (rows drawn with replacement), drawn an even number of resamples at a time:
    the generator's stream, hence every interval, is the one a single draw of all of them gives."""
    n = len(v)
    step = max(2, RESAMPLE_CELLS // max(n, 1) // 2 * 2)
    return np.concatenate([v[rng.integers(0, n, size=(min(step, resamples - i), n))].mean(axis=1)
                           for i in range(0, resamples, step)])


def _interval(means: np.ndarray) -> list[float]:
    lo, hi = np.percentile(means, [2.5, 97.5])
    return [round(float(lo), 4), round(float(hi), 4)]


def intervals(g: pd.DataFrame) -> dict:
    """Per sample (micro, as LLM-Planner counts) and mean over task types (macro, as the paper does): the value
    and its 95% bootstrap interval (rows resampled within each task type, seeded), for each BOOTSTRAP metric."""
    out = {"micro": {}, "macro": {}}
    for c in BOOTSTRAP:
        d = g[g[c].notna()]
        if d.empty:
            continue
        rng = np.random.default_rng(SEED)
        v = d[c].to_numpy(dtype=float)
        out["micro"][c] = {"value": round(float(v.mean()), 4), "ci95": _interval(bootstrap_means(v, rng))}
        types = [x[c].to_numpy(dtype=float) for _, x in d.groupby("task_type")]
        macro = np.mean([bootstrap_means(x, rng) for x in types], axis=0)
        out["macro"][c] = {"value": round(float(np.mean([x.mean() for x in types])), 4), "ci95": _interval(macro)}
    return out


def _means(g) -> dict:
    return {"n": len(g), "errors": int(g["is_error"].sum()),
            **{c: (round(float(g[c].mean()), 4) if g[c].notna().any() else None) for c in METRIC_COLUMNS}}


def aggregate(df: pd.DataFrame, run: dict | None = None) -> pd.DataFrame:
    """metrics.parquet: per split x task type x planner, from the sample rows; `run`: the RUN_COLUMNS values (else
    the first row's)."""
    if df.empty:
        return pd.DataFrame()
    s = scored(df)
    # a trajectory that could not be read has no type; only the columns the figures read are grouped
    cols = [c for c in ("split", "planner", "is_error", *METRIC_COLUMNS, "gen_seconds") if c in s]
    narrow = s[cols].assign(task_type=s["task_type"].fillna("(unknown)"))
    rows = []
    for (split, task_type, planner), g in narrow.groupby(["split", "task_type", "planner"], dropna=False):
        ci = intervals(g)["micro"]
        rows.append({"split": split, "task_type": task_type, "planner": planner, **_means(g),
                     **{f"{c}_{end}": (ci[c]["ci95"][k] if c in ci else None)
                        for c in BOOTSTRAP for k, end in ((0, "ci_low"), (1, "ci_high"))},
                     "gen_seconds": float(g["gen_seconds"].mean()) if g["gen_seconds"].notna().any() else None})
    m = pd.DataFrame(rows)
    for col in RUN_COLUMNS:
        m[col] = run[col] if run is not None else df[col].iloc[0]
    return m


def episode_figures(g: pd.DataFrame) -> dict:
    """A step-mode split's episodes: success, steps taken (mean), the share of commands the game refused, and the
    goal conditions met (mean fraction); error rows count as failures in success and goal, and in no step figure."""
    played = g[~g["is_error"]]
    steps = played["steps"].astype("float64")
    total = float(steps.sum())
    return {"episodes": len(g), "errors": int(g["is_error"].sum()), "success": round(float(g["success"].mean()), 4),
            "steps_mean": round(float(steps.mean()), 2) if len(played) else None,
            "invalid_command_rate": round(float(played["invalid_actions"].astype("float64").sum()) / total, 4)
            if total else None,
            "goal_fraction": round(float(g["goal_fraction"].mean()), 4)}


def failure_counts(g: pd.DataFrame) -> dict:
    """Rows per failure class (roblm.sim.failures), in the classes' order; `unknown`: rows never simulated."""
    c = Counter(g["failure_class"].fillna("unknown"))
    return {k: c[k] for k in (*FAILURE_CLASSES, "unknown") if c[k]}


def _actions_of(df: pd.DataFrame) -> dict:
    """action_counts of rows in memory (a table with step_acc and subtask)."""
    out: dict = defaultdict(lambda: {c: defaultdict(lambda: [0, 0]) for c in ACTION_COLUMNS})
    for col in ACTION_COLUMNS:
        for split, lst in zip(df["split"], df[col]):
            for x in (lst if lst is not None else ()):
                acc = out[split][col][x["action"]]
                acc[0] += bool(x["ok"])
                acc[1] += 1
    return out


def rules_disagree(s: pd.DataFrame) -> dict:
    """Simulated rows whose verdict the other goal rules (roblm.sim.goals.GOAL_RULES) would change: success here
    and not there (`only_these_rules`), or the reverse (`only_other_rules`)."""
    d = s[s["success_other_rules"].notna() & s["success"].notna() & ~s["is_error"]]
    here, there = d["success"].astype(bool), d["success_other_rules"].astype(bool)
    diff = d[here != there]
    return {"rows": int(len(diff)), "of": int(len(d)), "only_these_rules": int((here & ~there).sum()),
            "only_other_rules": int((~here & there).sum()),
            "examples": sorted(set(diff.split + "/" + diff.trial_id))[:20]}


def summarize(df: pd.DataFrame, metrics: pd.DataFrame, actions: dict | None = None) -> dict:
    """summary.json: per split the overall means, the mean over task types (the paper's figure), per task type,
    step accuracy and sub-task success per action; failure reasons; every failed sample. `actions`: action_counts
    of the run (else counted from df's step_acc and subtask)."""
    actions = actions if actions is not None else _actions_of(df)
    s = scored(df)
    out: dict = {"rows": len(df), "errors": int(s["is_error"].sum()), "by_split": {}}
    per_split = [c for c in ("split", "task_type", "is_error", *METRIC_COLUMNS, "failure_class", "replan", "n_replans",
                             "loop", "steps", "invalid_actions") if c in s]
    for split, g in s[per_split].groupby("split"):
        m = metrics[metrics.split == split]
        typed = m[m.task_type != "(unknown)"]
        counts = actions.get(split) or {c: {} for c in ACTION_COLUMNS}
        rate = lambda col: {a: round(v[0] / v[1], 4) for a, v in sorted(counts[col].items()) if v[1]}  # noqa: E731
        typed_rows = g[g.task_type.notna()]
        out["by_split"][split] = {
            **_means(g),
            **intervals(typed_rows),
            "mean_over_task_types": {c: (round(float(typed[c].mean()), 4) if typed[c].notna().any() else None)
                                     for c in METRIC_COLUMNS},
            "by_task_type": {r["task_type"]: {k: r[k] for k in ("n", "errors", *METRIC_COLUMNS)}
                             for r in m.to_dict("records")},
            "step_accuracy_by_action": rate("step_acc"),
            "subtask_success_by_action": rate("subtask"),
        }
        if "failure_class" in g:
            out["by_split"][split]["failure_classes"] = failure_counts(g)
            out["by_split"][split]["failure_classes_by_task_type"] = {
                t: failure_counts(x) for t, x in g[g.task_type.notna()].groupby("task_type")}
        if "loop" in g and (g["loop"] == "step").all() and "steps" in g:   # episodes: how they were played
            out["by_split"][split]["episodes"] = episode_figures(g)
        if "replan" in g and g["replan"].fillna(0).max() > 0:   # --replan R: how often it replanned
            n = g["n_replans"].fillna(0)
            out["by_split"][split]["replanning"] = {"samples_replanned": round(float((n > 0).mean()), 4),
                                                    "replans_per_sample": round(float(n.mean()), 4)}
    if "failure_class" in s:
        out["failure_classes"] = failure_counts(s)
    if "success_other_rules" in s:
        out["goal_rules_disagree"] = rules_disagree(s)
    if "goal_at_start" in s:   # scenes whose goal holds before any step: a reconstruction defect (docs/analysis.md)
        at_start = s[s["goal_at_start"].fillna(False).astype(bool)]
        out["goal_at_start"] = {"rows": len(at_start), "trajectories": int(at_start.trial_id.nunique()),
                                "examples": sorted(set(at_start.split + "/" + at_start.trial_id))[:20]}
    failed = s.loc[s["success"] == 0.0, [c for c in ("split", "trial_id", "annotation", "sample", "task", "is_error",
                                                      "error", "error_kind", "failure_reason") if c in s]]
    reasons = Counter(("error: " + r.error_kind) if r.is_error else str(r.failure_reason).split(": ")[-1]
                      for r in failed.itertuples())
    out["failure_reasons"] = dict(reasons.most_common())
    # the first failures, for reading (the rows have them all): a large run's every failure would swamp the file
    out["failures"] = [{"split": r.split, "trial_id": r.trial_id, "annotation": int(r.annotation), "sample": int(r.sample),
                        "task": r.task, "reason": r.error if r.is_error else r.failure_reason}
                       for r in failed.head(FAILURES_LISTED).itertuples()]
    out["failures_total"] = len(failed)
    return out
