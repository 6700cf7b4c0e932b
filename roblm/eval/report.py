"""`roblm report`: Markdown tables in the paper's layout and PNG plots from one or more result runs."""
from __future__ import annotations

import sys
from collections import defaultdict
from pathlib import Path

import pandas as pd

from roblm.alfred.trajectories import HIGH_ACTIONS, TASK_TYPES
from roblm.eval.runs import load_run, run_dirs as expand_sweeps, unfinished
from roblm.eval.summary import BOOTSTRAP, aggregate, intervals
from roblm.sim.failures import DESCRIPTIONS, FAILURE_CLASSES

def _md(df: pd.DataFrame) -> str:
    cols = list(df.columns)
    lines = ["| " + " | ".join(map(str, cols)) + " |", "|" + "---|" * len(cols)]
    for _, row in df.iterrows():
        # a figure that does not apply (an agent's commands against the expert's plan) is "–", never 0
        lines.append("| " + " | ".join(("–" if v != v else f"{v:.3f}") if isinstance(v, float) else
                                       ("–" if v is None else str(v)) for v in row) + " |")
    return "\n".join(lines)


def accuracy_table(runs: dict[str, pd.DataFrame], split: str) -> pd.DataFrame:
    rows = []
    for t in [*TASK_TYPES, "mean"]:
        row = {"task type": t}
        for label, df in runs.items():
            d = df[df.split == split]
            if t != "mean":
                d = d[d.task_type == t]
                vals = {k: d[k].mean() for k in ("action_acc", "argument_acc", "full_acc", "success")}
            else:  # mean over task types, as the paper reports
                vals = d.groupby("task_type")[["action_acc", "argument_acc", "full_acc", "success"]].mean().mean().to_dict()
            for k, short in (("action_acc", "act"), ("argument_acc", "arg"), ("full_acc", "full"), ("success", "SR")):
                row[f"{label} {short}"] = vals.get(k, float("nan"))
        rows.append(row)
    return pd.DataFrame(rows)


def interval_table(runs: dict[str, pd.DataFrame], split: str) -> pd.DataFrame:
    """Exact match, action and argument accuracy and success per sample (micro) and over task types (macro),
    each with its 95% bootstrap interval (roblm.eval.summary.intervals, as summary.json has them)."""
    rows = []
    for label, df in runs.items():
        d = df[(df.split == split) & df.task_type.notna()]
        if d.empty:
            continue
        iv = intervals(d)
        for kind in ("micro", "macro"):
            rows.append({"run": label, "mean": kind, **{
                c: (f"{iv[kind][c]['value']:.3f} [{iv[kind][c]['ci95'][0]:.3f}, {iv[kind][c]['ci95'][1]:.3f}]"
                    if c in iv[kind] else "–") for c in BOOTSTRAP}})
    return pd.DataFrame(rows)


def subtask_table(runs: dict[str, pd.DataFrame]) -> pd.DataFrame:
    rows = []
    for label, df in runs.items():
        for split in sorted(df.split.unique()):
            acc = defaultdict(list)
            for sub in df[df.split == split].get("subtask", pd.Series(dtype=object)).dropna():
                for s in sub:
                    acc[s["action"]].append(bool(s["ok"]))
            rows.append({"run": label, "split": split,
                         **{a: (sum(acc[a]) / len(acc[a]) if acc[a] else float("nan")) for a in HIGH_ACTIONS}})
    return pd.DataFrame(rows)


def failure_table(runs: dict[str, pd.DataFrame]) -> pd.DataFrame:
    """Share of each run's rows per failure class (roblm.sim.failures), per split; goal_at_start: rows whose goal
    held before any step (a scene defect); rules_disagree: rows whose success the other goal rules would change."""
    rows = []
    for label, df in runs.items():
        for split in sorted(df.split.unique()):
            d = df[df.split == split]
            fc = d["failure_class"].fillna("unknown") if "failure_class" in d else pd.Series(["unknown"] * len(d))
            rows.append({"run": label, "split": split, "n": len(d),
                         **{c: float((fc == c).mean()) for c in (*FAILURE_CLASSES, "unknown")},
                         "goal_at_start": int(d["goal_at_start"].fillna(False).astype(bool).sum()) if "goal_at_start" in d else 0,
                         "rules_disagree": _disagree(d)})
    return pd.DataFrame(rows)


def _disagree(d: pd.DataFrame) -> int:
    if "success_other_rules" not in d:
        return 0
    ok = d["success_other_rules"].notna() & d["success"].notna()
    return int((d.loc[ok, "success"].astype(bool) != d.loc[ok, "success_other_rules"].astype(bool)).sum())


def speed_table(runs: dict[str, pd.DataFrame]) -> pd.DataFrame:
    rows = []
    for label, df in runs.items():
        g = df["gen_seconds"].astype(float).mean() if "gen_seconds" in df else float("nan")
        rows.append({"run": label, "rows": len(df), "errors": int(df["error"].notna().sum()),
                     "seconds per plan": g, "plans per s": (1.0 / g) if g and g > 0 else float("nan")})
    return pd.DataFrame(rows)


PLOTTED = (("full_acc", "full-plan accuracy"), ("success", "task success"))


def plot(runs: dict[str, pd.DataFrame], path: Path) -> None:
    """Full-plan accuracy and task success per task type and split, one bar per run, with 95% bootstrap intervals
    as error bars; one legend under the panels, clear of every bar."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    splits = sorted({s for df in runs.values() for s in df.split.unique()})
    metrics = {label: aggregate(df) for label, df in runs.items()}
    fig, axes = plt.subplots(len(splits), len(PLOTTED), figsize=(16, 3.6 * len(splits) + 0.9), squeeze=False)
    width = 0.8 / max(1, len(runs))
    for row, split in zip(axes, splits):
        for ax, (col, name) in zip(row, PLOTTED):
            for k, (label, m) in enumerate(metrics.items()):
                d = m[m.split == split].set_index("task_type").reindex(list(TASK_TYPES))
                vals = d[col].to_numpy(dtype=float)
                err = [vals - d[f"{col}_ci_low"].to_numpy(dtype=float), d[f"{col}_ci_high"].to_numpy(dtype=float) - vals]
                ax.bar([i + k * width for i in range(len(TASK_TYPES))], vals, width, yerr=err, capsize=2, label=label,
                       color=f"C{k}")
            ax.set_xticks([i + width * (len(runs) - 1) / 2 for i in range(len(TASK_TYPES))])
            ax.set_xticklabels([t.replace("_", " ").replace("then place in recep", "& place").replace("pick and place ", "")
                                for t in TASK_TYPES], rotation=20, fontsize=7, ha="right")
            ax.set_ylim(0, 1.05)
            ax.set_ylabel(f"{name} (95% CI)", fontsize=8)
            ax.set_title(f"{split}: {name}", fontsize=9)
    handles, labels = axes[0, 0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=min(4, len(runs)), fontsize=8, frameon=False)
    fig.tight_layout(rect=(0, 0.04 + 0.03 * ((len(runs) - 1) // 4), 1, 1))
    fig.savefig(path, dpi=110)
    plt.close(fig)


def answer_table(runs: dict[str, pd.DataFrame]) -> pd.DataFrame:
    """For runs whose plans are answers read by roblm (`--planner llm`, `file`): per split, how many answers came
    in each form (roblm.planners.answers.FORMS), how many had sentences skipped, and how many sentences."""
    from roblm.planners.answers import FORMS
    rows = []
    for label, df in runs.items():
        if "answer_form" not in df or df["answer_form"].isna().all():
            continue
        for split in sorted(df.split.unique()):
            d = df[df.split == split]
            forms = d["answer_form"].fillna("none")
            errs = d["answer_errors"] if "answer_errors" in d else pd.Series([None] * len(d), index=d.index)
            n_err = errs.map(lambda e: 0 if e is None or (isinstance(e, float) and pd.isna(e)) else len(e))
            rows.append({"run": label, "split": split, "answers": len(d),
                         **{f: int((forms == f).sum()) for f in FORMS if (forms == f).any() or f == "unmapped"},
                         "with skipped sentences": int((n_err > 0).sum()), "sentences skipped": int(n_err.sum())})
    return pd.DataFrame(rows).fillna(0)


def failure_plot(runs: dict[str, pd.DataFrame], path: Path) -> None:
    """Share of rows per failure class, a stacked bar per run and split."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    t = failure_table(runs)
    classes = [c for c in (*FAILURE_CLASSES, "unknown") if c in t and t[c].sum() > 0]
    labels = [f"{r['run']}\n{r['split']}" for _, r in t.iterrows()]
    fig, ax = plt.subplots(figsize=(11, 0.55 * len(t) + 1.4))
    left = [0.0] * len(t)
    for c in classes:
        ax.barh(labels, t[c], left=left, label=c)
        left = [a + b for a, b in zip(left, t[c])]
    ax.set_xlim(0, 1)
    ax.set_xlabel("share of rows")
    ax.invert_yaxis()
    ax.legend(fontsize=8, ncol=min(5, len(classes)), loc="upper center", bbox_to_anchor=(0.5, -0.12 - 0.3 / len(t)))
    ax.set_title("why plans failed (failure class)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def report(run_dirs: list[str], out: str | None = None, html: bool = False, layouts: str | None = None) -> Path:
    """Write `report.md`, `accuracy.png` and `failures.png` (into `out`, default the first run's folder); with
    `html`, also the static `report.html` (roblm.eval.html_report). A sweep folder stands for its runs."""
    run_dirs = expand_sweeps(run_dirs)
    runs: dict[str, pd.DataFrame] = {}
    for d in run_dirs:
        label, df = load_run(d)
        # two runs of one label are told apart by their folders (a third, by its place in the list)
        for cand in (label, f"{label} [{Path(d).name}]", f"{label} [{Path(d).parent.name}/{Path(d).name}]",
                     f"{label} [{len(runs) + 1}]"):
            if cand not in runs:
                runs[cand] = df
                break
    out_dir = Path(out or run_dirs[0])
    out_dir.mkdir(parents=True, exist_ok=True)
    parts = ["# roblm report", "", "Runs: " + ", ".join(f"`{d}`" for d in run_dirs), ""]
    for d in run_dirs:   # a run still missing shards is said at the top, and on stderr
        why = unfinished(d)
        if why:
            parts += [f"**Unfinished**: {why}.", ""]
            print(f"roblm report: {why}", file=sys.stderr)
    tables = []
    for split in sorted({s for df in runs.values() for s in df.split.unique()}):
        acc, iv = accuracy_table(runs, split), interval_table(runs, split)
        tables += [(f"Accuracy per task type, {split}", acc), (f"Per sample (micro) and over task types (macro), {split}", iv)]
        parts += [f"## Accuracy per task type, {split}", "",
                  "act / arg / full: action, argument and full-plan accuracy; SR: task success in simulation.", "",
                  _md(acc), "",
                  f"### Per sample (micro) and over task types (macro), {split}", "",
                  "Value [95% bootstrap interval, 1000 resamples within task types]; full_acc is the plan's exact match.",
                  "", _md(iv), ""]
    fails, subs, speed = failure_table(runs), subtask_table(runs), speed_table(runs)
    answers = answer_table(runs)
    if not answers.empty:
        tables.append(("How the answers were read", answers))
        parts += ["## How the answers were read", "",
                  "Answers per form the reader found (docs/planners.md), and those with sentences it skipped "
                  "(`answer_errors`: an open, close or look step, a sentence with no action, parts read as one step).",
                  "", _md(answers), ""]
    tables += [("Why plans failed (share of rows per failure class)", fails), ("Sub-task success per action type", subs),
               ("Speed", speed)]
    parts += ["## Why plans failed", "", "Share of rows per failure class (docs/analysis.md): " +
              "; ".join(f"{c}: {d}" for c, d in DESCRIPTIONS.items()) + ".", "", _md(fails), "",
              "![failure classes](failures.png)", "",
              "## Sub-task success per action type", "", _md(subs), "",
              "## Speed", "", _md(speed), "", "![accuracy per task type](accuracy.png)", ""]
    plot(runs, out_dir / "accuracy.png")
    failure_plot(runs, out_dir / "failures.png")
    path = out_dir / "report.md"
    path.write_text("\n".join(parts))
    if html:
        from roblm.eval.html_report import write_html
        write_html(runs, run_dirs, tables, [out_dir / "accuracy.png", out_dir / "failures.png"], out_dir, layouts)
    return path


def register_cli(sub) -> None:
    p = sub.add_parser("report", help="tables and plots from result runs (and a static HTML report)")
    p.add_argument("runs", nargs="+", help="results/<run> folders (a sweep's folder: its runs)")
    p.add_argument("--out", default=None, help="folder for report.md and its plots (default: the first run)")
    p.add_argument("--html", action="store_true",
                   help="also write report.html: the tables, the plots and every sample (goal, context, plan against "
                        "the expert's, step outcomes, a map of the floor plan); opens from disk")
    p.add_argument("--layouts", default=None,
                   help="layouts folder for the maps (default: the run's own, else ROBLM_LAYOUTS or $ROBLM_ALFRED/layouts)")

    def run(args) -> int:
        path = report(args.runs, args.out, args.html, args.layouts)
        print(path)
        if args.html:
            print(path.with_name("report.html"))
        return 0
    p.set_defaults(func=run)
