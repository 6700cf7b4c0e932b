"""`roblm compare`: runs paired on the samples they share: differences with paired bootstrap intervals, McNemar."""
from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pandas as pd

from roblm.errors import UserError
from roblm.alfred.trajectories import TASK_TYPES
from roblm.eval.runs import load_run, read_config, run_dirs as expand_sweeps
from roblm.eval.summary import bootstrap_means

KEY = ["split", "trial_id", "annotation", "sample"]
METRICS = {"success": "success", "exact_match": "full_acc"}
RESAMPLES, SEED = 2000, 0
LISTED = 10


def mcnemar_exact(b: int, c: int) -> float:
    """McNemar's exact test: the two-sided binomial p of the discordant pairs (b: only A succeeds, c: only B)."""
    n = b + c
    if n == 0:
        return 1.0
    tail = sum(math.comb(n, k) for k in range(min(b, c) + 1)) / 2 ** n
    return min(1.0, 2 * tail)


def mcnemar_log10(b: int, c: int) -> float:
    """log10 of McNemar's exact p, from the integers (the float p underflows past ~1000 discordant pairs)."""
    n = b + c
    if n == 0:
        return 0.0
    tail2 = 2 * sum(math.comb(n, k) for k in range(min(b, c) + 1))
    return min(0.0, math.log10(tail2) - n * math.log10(2))


def mcnemar(b: int, c: int) -> dict:
    """only A / only B, p to 4 significant digits (never rounded to 0 while it is a float), its exact log10."""
    return {"only_a": b, "only_b": c, "p": float(f"{mcnemar_exact(b, c):.4g}"), "log10_p": round(mcnemar_log10(b, c), 4)}


def paired_difference(a: np.ndarray, b: np.ndarray, rng: np.random.Generator) -> dict:
    """Mean of b - a over paired samples, with the 95% interval of RESAMPLES paired bootstrap resamples."""
    d = b.astype(float) - a.astype(float)
    if len(d) == 0:
        return {"value": None, "ci95": [None, None]}
    means = bootstrap_means(d, rng, RESAMPLES)
    lo, hi = np.percentile(means, [2.5, 97.5])
    return {"value": round(float(d.mean()), 4), "ci95": [round(float(lo), 4), round(float(hi), 4)]}


def _group(a: pd.DataFrame, b: pd.DataFrame) -> dict:
    """One group's figures: each run's means, the paired differences, and McNemar on success."""
    rng = np.random.default_rng(SEED)
    out = {"n": len(a)}
    for name, col in METRICS.items():
        va, vb = a[col].fillna(0).to_numpy(dtype=float), b[col].fillna(0).to_numpy(dtype=float)
        out[name] = {"a": round(float(va.mean()), 4) if len(va) else None,
                     "b": round(float(vb.mean()), 4) if len(vb) else None,
                     "difference": paired_difference(va, vb, rng)}
    sa, sb = a["success"].fillna(0).to_numpy() > 0, b["success"].fillna(0).to_numpy() > 0
    only_a, only_b = int((sa & ~sb).sum()), int((~sa & sb).sum())
    out["success"]["mcnemar"] = mcnemar(only_a, only_b)
    return out


def config_diff(configs: dict[str, dict]) -> dict[str, dict[str, object]]:
    """Settings whose values differ between the runs: setting -> run -> value."""
    keys = sorted({k for c in configs.values() for k in c})
    return {k: {r: c.get(k) for r, c in configs.items()} for k in keys
            if len({json.dumps(c.get(k), sort_keys=True, default=str) for c in configs.values()}) > 1}


def paired(runs: dict[str, pd.DataFrame], intersect: bool) -> tuple[dict[str, pd.DataFrame], dict]:
    """The runs' rows on the samples every run has, in one order; different sample sets are a UserError unless
    `intersect` (then the shared ones, and how many each run had beyond them)."""
    keys = {label: set(map(tuple, df[KEY].astype(str).to_numpy())) for label, df in runs.items()}
    for label, df in runs.items():
        if df.duplicated(KEY).any():
            raise UserError(f"run {label}: {int(df.duplicated(KEY).sum())} rows repeat a sample key ({', '.join(KEY)})")
    shared = set.intersection(*keys.values())
    beyond = {label: len(k - shared) for label, k in keys.items()}
    if any(beyond.values()) and not intersect:
        raise UserError("the runs cover different samples: " + "; ".join(
            f"{label} has {len(keys[label])} ({beyond[label]} not in every other run)" for label in runs) +
            f"; {len(shared)} are shared. Pass --intersect to compare on the shared ones")
    if not shared:
        raise UserError("the runs share no sample: nothing to compare")
    out = {}
    for label, df in runs.items():
        k = df[KEY].astype(str).apply(tuple, axis=1)
        out[label] = df[k.isin(shared)].assign(_k=k).sort_values("_k").reset_index(drop=True)
    return out, {"shared": len(shared), "beyond_shared": beyond}


def compare(run_dirs: list[str], out: str, intersect: bool = False) -> dict:
    """compare.json, compare.md and compare.png in `out`: every run against the first, paired (a sweep folder
    stands for its runs)."""
    run_dirs = expand_sweeps(run_dirs)
    if len(run_dirs) < 2:
        raise UserError("roblm compare needs two runs or more")
    runs, configs = {}, {}
    for d in run_dirs:
        label, df = load_run(d)
        label = label if label not in runs else f"{label} [{Path(d).name}]"
        label = label if label not in runs else d
        runs[label], configs[label] = df, read_config(d)
    rows, samples = paired(runs, intersect)
    labels = list(rows)
    base = labels[0]
    result = {"runs": {label: d for label, d in zip(labels, run_dirs)}, "baseline": base, "samples": samples,
              "config_diff": config_diff(configs), "bootstrap": {"resamples": RESAMPLES, "seed": SEED, "paired": True},
              "comparisons": []}
    a = rows[base]
    for label in labels[1:]:
        b = rows[label]
        comp = {"a": base, "b": label, "overall": _group(a, b), "by_split": {}}
        for split in sorted(a.split.unique()):
            m = (a.split == split).to_numpy()
            by_type = {}
            for t in [t for t in TASK_TYPES if t in set(a.task_type[m])] + \
                     sorted(set(a.task_type[m].dropna()) - set(TASK_TYPES)):
                mt = m & (a.task_type == t).to_numpy()
                by_type[t] = _group(a[mt], b[mt])
            comp["by_split"][split] = {"all": _group(a[m], b[m]), "by_task_type": by_type}
        result["comparisons"].append(comp)
    out_dir = Path(out)
    out_dir.mkdir(parents=True, exist_ok=True)
    (out_dir / "compare.json").write_text(json.dumps(result, indent=2, default=str))
    (out_dir / "compare.md").write_text(render(result))
    plot(result, out_dir / "compare.png")
    return result


def _p(mc: dict) -> str:
    """McNemar's p for reading: the float, or where it underflowed (past ~1000 discordant pairs) from log10_p."""
    if mc["p"] > 0 or "log10_p" not in mc:
        return f"{mc['p']:.3g}" if mc["p"] > 0 else "< 1e-300"
    exp = math.floor(mc["log10_p"])
    return f"{10 ** (mc['log10_p'] - exp):.2g}e{exp}"


def _fmt(g: dict, metric: str) -> str:
    d = g[metric]["difference"]
    if d["value"] is None:
        return "–"
    return f"{d['value']:+.3f} [{d['ci95'][0]:+.3f}, {d['ci95'][1]:+.3f}]"


def render(r: dict) -> str:
    """compare.md: the config diff, then per comparison a table per split (task types, then all) and overall."""
    lines = ["# roblm compare", "", "Runs (the first is the baseline A; each other run is B):", ""]
    lines += [f"- `{label}`: `{d}`" for label, d in r["runs"].items()]
    s = r["samples"]
    lines += ["", f"Paired on {s['shared']} samples every run has" +
              ("" if not any(s["beyond_shared"].values()) else " (--intersect; beyond them: " +
               ", ".join(f"{k} {v}" for k, v in s["beyond_shared"].items()) + ")") + ".", "",
              "## What differs between the runs' configurations", ""]
    diff = r["config_diff"]
    if diff:
        lines += ["| setting | " + " | ".join(r["runs"]) + " |", "|---" * (len(r["runs"]) + 1) + "|"]
        lines += [f"| {k} | " + " | ".join(f"`{json.dumps(v.get(label), default=str)[:60]}`" for label in r["runs"])
                  + " |" for k, v in diff.items()]
    else:
        lines.append("Nothing: the same configuration.")
    for c in r["comparisons"]:
        lines += ["", f"## B = `{c['b']}` against A = `{c['a']}`", "",
                  "Differences are B - A with a 95% paired bootstrap interval "
                  f"({r['bootstrap']['resamples']} resamples); McNemar: exact test on success (only A / only B "
                  "succeeds).", ""]
        head = "| group | n | SR A | SR B | SR B - A | McNemar p (only A / only B) | EM A | EM B | EM B - A |"
        for split, g in [("all splits", {"all": c["overall"], "by_task_type": {}})] + list(c["by_split"].items()):
            lines += [f"### {split}", "", head, "|---" * 9 + "|"]
            for name, x in list(g["by_task_type"].items()) + [("**all**", g["all"])]:
                mc = x["success"]["mcnemar"]
                lines.append(f"| {name} | {x['n']} | {x['success']['a']:.3f} | {x['success']['b']:.3f} | "
                             f"{_fmt(x, 'success')} | {_p(mc)} ({mc['only_a']} / {mc['only_b']}) | "
                             f"{x['exact_match']['a']:.3f} | {x['exact_match']['b']:.3f} | {_fmt(x, 'exact_match')} |")
            lines.append("")
    lines += ["![per task type differences](compare.png)", ""]
    return "\n".join(lines)


def plot(r: dict, path: Path) -> None:
    """Success difference (B - A) per task type and split, with its paired interval; one marker per run B."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    splits = sorted({s for c in r["comparisons"] for s in c["by_split"]})
    fig, axes = plt.subplots(1, len(splits), figsize=(6.5 * len(splits), 4.2), squeeze=False, sharey=True)
    for ax, split in zip(axes[0], splits):
        for k, c in enumerate(r["comparisons"]):
            g = c["by_split"].get(split, {"by_task_type": {}, "all": None})
            items = list(g["by_task_type"].items()) + ([("all", g["all"])] if g["all"] else [])
            ys = np.arange(len(items)) + 0.15 * (k - (len(r["comparisons"]) - 1) / 2)
            v = [x["success"]["difference"]["value"] or 0.0 for _, x in items]
            lo = [v[i] - (x["success"]["difference"]["ci95"][0] or 0.0) for i, (_, x) in enumerate(items)]
            hi = [(x["success"]["difference"]["ci95"][1] or 0.0) - v[i] for i, (_, x) in enumerate(items)]
            ax.errorbar(v, ys, xerr=[lo, hi], fmt="o", capsize=3, label=c["b"])
            ax.set_yticks(np.arange(len(items)))
            ax.set_yticklabels([t.replace("_", " ").replace("then place in recep", "& place") for t, _ in items],
                               fontsize=8)
        ax.axvline(0, color="grey", lw=0.8)
        ax.set_xlabel(f"success, B - A (95% paired bootstrap); A = {r['baseline']}", fontsize=8)
        ax.set_title(split)
        ax.legend(fontsize=7, loc="lower right")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def register_cli(sub) -> None:
    p = sub.add_parser("compare", help="runs paired on their shared samples: differences, intervals, McNemar")
    p.add_argument("runs", nargs="+", help="results/<run> folders (a sweep's folder: its runs); the first is the baseline every other "
                        "is compared with")
    p.add_argument("--out", required=True, help="folder for compare.json, compare.md and compare.png")
    p.add_argument("--intersect", action="store_true",
                   help="compare on the samples every run has (without it, runs over different samples exit 2)")

    def run(args) -> int:
        r = compare(args.runs, args.out, args.intersect)
        for c in r["comparisons"]:
            o = c["overall"]
            print(f"{c['b']} - {c['a']}: success {_fmt(o, 'success')} (McNemar p {_p(o['success']['mcnemar'])}),"
                  f" exact match {_fmt(o, 'exact_match')}, n {o['n']}")
        print(Path(args.out) / "compare.md")
        return 0
    p.set_defaults(func=run)
