"""Time `roblm prepare` on the whole ALFRED archive; sequence lengths per context mode, words vs symbols."""
from __future__ import annotations

import sys
import tempfile
import time
from pathlib import Path

import pandas as pd

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from benchmarks.common import ALFRED, save  # noqa: E402
from roblm.dataset.prepare import CONTEXT_COLUMNS, PrepareOptions, prepare  # noqa: E402
from roblm.dataset.samples import STEPS_COLUMN  # noqa: E402


def main() -> None:
    with tempfile.TemporaryDirectory() as out:
        t0 = time.perf_counter()
        summary = prepare(PrepareOptions(str(ALFRED), str(ALFRED / "layouts"), out, progress=False))
        seconds = time.perf_counter() - t0
        df = pd.concat([pd.read_parquet(Path(out) / f"{s}.parquet") for s in ("train", "valid_seen", "valid_unseen")])
    lengths = {}
    for col in ("goal", STEPS_COLUMN, "plan", *CONTEXT_COLUMNS):
        words = df[col].str.split().str.len()
        lengths[col] = {"whitespace_tokens_mean": round(float(words.mean()), 1),
                        "whitespace_tokens_p95": float(words.quantile(0.95)),
                        "chars_mean": round(float(df[col].str.len().mean()), 1)}
    save("prepare", {"archive": str(ALFRED / "json_2.1.0.tar.xz"), "seconds_whole_archive": round(seconds, 1),
                     "rows": summary["rows"], "skipped": summary["skipped"],
                     "containment_agreement": {k: v["agreement"] for k, v in summary["containment_leave_one_out"].items()},
                     "lengths": lengths})


if __name__ == "__main__":
    main()
