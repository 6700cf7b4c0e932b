"""Plans from a file (`--planner file --plans PATH`): JSONL, Parquet or CSV rows of split, trial_id, annotation,
plan (and optionally sample), made by any program, scored and simulated like roblm's own."""
from __future__ import annotations

import json
from pathlib import Path

import pandas as pd

from roblm import storage
from roblm.dataset.samples import splits_domain
from roblm.options import OptionError
from roblm.planners.base import Planned, Planner
from roblm.planners.guard import error_planned
from roblm.planners.answers import Vocabulary, answer_counts, mapped_plans

KEY = ("split", "trial_id", "annotation")
COLUMNS = (*KEY, "plan")
UNMATCHED_LISTED = 20


def read_plans(path: str) -> dict[tuple[str, str, int], list[str]]:
    """(split, trial_id, annotation) -> its plans in `sample` order; a bad file is a ValueError naming the row."""
    local = Path(storage.local(path))
    suffix = "".join(local.suffixes[-2:]) if local.suffix == ".gz" else local.suffix
    try:
        if suffix in (".jsonl", ".json", ".jsonl.gz"):
            df = pd.read_json(local, lines=True, dtype={"trial_id": str, "split": str})
        elif suffix == ".parquet":
            df = pd.read_parquet(local)
        elif suffix in (".csv", ".csv.gz"):
            df = pd.read_csv(local, dtype={"trial_id": str, "split": str, "plan": str}, keep_default_na=False)
        else:
            raise OptionError(f"--plans {path}: a .jsonl, .parquet or .csv file is expected")
    except (ValueError, OSError, json.JSONDecodeError) as e:
        if str(e).startswith("--plans"):
            raise
        raise OptionError(f"--plans {path}: cannot be read ({type(e).__name__}: {str(e)[:200]})") from e
    missing = [c for c in COLUMNS if c not in df.columns]
    if missing:
        raise OptionError(f"--plans {path}: no column(s) {', '.join(missing)} (it has {', '.join(map(str, df.columns))})")
    if "sample" not in df.columns:
        df["sample"] = 0
    for c in ("annotation", "sample"):
        bad = pd.to_numeric(df[c], errors="coerce")
        if bad.isna().any() or (bad % 1 != 0).any():
            i = int(bad.index[bad.isna() | (bad % 1 != 0)][0])
            raise OptionError(f"--plans {path}: row {i}: {c} {df[c].iloc[i]!r} is not a whole number")
        df[c] = bad.astype(int)
    dup = df.duplicated(list(KEY) + ["sample"], keep=False)
    if dup.any():
        r = df[dup].iloc[0]
        rows = list(df.index[dup & (df.split == r.split) & (df.trial_id == r.trial_id) &
                             (df.annotation == r.annotation) & (df["sample"] == r["sample"])])
        raise OptionError(f"--plans {path}: duplicate key split={r.split} trial_id={r.trial_id} "
                         f"annotation={r.annotation} sample={r['sample']} (rows {', '.join(map(str, rows))}); "
                         f"{int(dup.sum())} rows share a key")
    out: dict = {}
    for r in df.sort_values(list(KEY) + ["sample"]).itertuples(index=True):
        out.setdefault((str(r.split), str(r.trial_id), int(r.annotation)), []).append(plan_text(r.plan, path, r.Index))
    return out


class PlanField(str):
    """A plans-file row whose `plan` is no plan text: its message, and its sample's error row."""


def plan_text(value, path: str, row: int) -> str:
    """A row's `plan` as text: a text, or a list of step texts (one a line); anything else (null, a number, a
    mapping, a list of other things) a PlanField naming the file and row."""
    if isinstance(value, str):
        return value
    if hasattr(value, "tolist"):   # Parquet and JSON lists come as arrays
        value = value.tolist()
    if isinstance(value, (list, tuple)) and all(isinstance(v, str) for v in value):
        return "\n".join(value)
    null = value is None or value is pd.NA or value is pd.NaT or isinstance(value, float) and value != value
    what = "null" if null else f"{type(value).__name__} {value!r:.80}"
    return PlanField(f"{path}: row {row}: plan is {what}, not a plan text or a list of step texts")


class FilePlanner(Planner):
    """Each sample's plans from the file (mapped onto the grammar as an LLM's answers are); no plan: an error row."""

    name = "file"
    inline = True     # a lookup: it runs beside the simulator

    @classmethod
    def check(cls, cfg) -> None:
        if not cfg.plans:
            raise OptionError("--planner file needs --plans PATH (JSONL, Parquet or CSV)")
        read_plans(cfg.plans)

    def __init__(self, cfg, world=None):
        super().__init__(cfg, world)
        self.plans = read_plans(cfg.plans)
        self.domain = splits_domain(cfg.data, cfg.splits) if cfg.data else frozenset()

    def plan(self, rows: list[dict]) -> list[Planned]:
        out = []
        for r in rows:
            key = (r["split"], r["trial_id"], int(r["annotation"]))
            texts = self.plans.get(key)
            if texts is None:
                out.append(error_planned("file", "MissingPlan", f"no plan in {self.cfg.plans} for split={key[0]} "
                                                                f"trial_id={key[1]} annotation={key[2]}"))
                continue
            bad = next((t for t in texts if isinstance(t, PlanField)), None)
            if bad is not None:
                out.append(error_planned("file", "PlanField", bad))
                continue
            mapped, per_text = mapped_plans(texts, Vocabulary.for_row(self.domain, r))
            out.append(Planned(mapped, 0.0, fields={"per_text": per_text}))
        return out

    summary_columns = ("answer_form", "answer_errors")

    @staticmethod
    def summarize(df, cfg=None) -> dict:
        """How the file's keys matched the run's samples: plans used, samples without one, keys of no sample."""
        if cfg is None or not cfg.plans:
            return {}
        plans = read_plans(cfg.plans)
        run = {(r.split, r.trial_id, int(r.annotation)) for r in df[list(KEY)].drop_duplicates().itertuples()}
        unmatched = sorted(k for k in plans if k not in run)
        return {"plans_file": {"path": cfg.plans, "keys": len(plans), "plans": sum(map(len, plans.values())),
                               "samples_with_plan": len(run & plans.keys()), "samples_without_plan": len(run - plans.keys()),
                               "keys_matching_no_sample": len(unmatched),
                               "unmatched_examples": ["/".join(map(str, k)) for k in unmatched[:UNMATCHED_LISTED]],
                               **answer_counts(df)}}
