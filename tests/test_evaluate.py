"""`roblm evaluate`: one process, the same per-sample code as the distributed job."""
import json

import pandas as pd

from roblm.cli import main
from roblm.distributed import EvalConfig, run_local
from tests.conftest import LAYOUTS, SAMPLE

KEY = ["split", "trial_id", "annotation", "sample"]
SAME = ["generated", "parsed", "action_acc", "argument_acc", "full_acc", "success", "goal_fraction"]


def test_evaluate_simulate_equals_the_distributed_rows(prepared_sample, tiny_checkpoint, tmp_path):
    out, summary = tmp_path / "ev", tmp_path / "ev.json"
    assert main(["evaluate", "--checkpoint", str(tiny_checkpoint), "--data", str(prepared_sample), "--simulate",
                 "--alfred", str(SAMPLE), "--layouts", str(LAYOUTS), "--out", str(out), "--summary-json", str(summary),
                 "--no-progress"]) == 0
    rows = pd.concat([pd.read_parquet(out / f"{s}.parquet") for s in ("valid_seen", "valid_unseen")])
    assert len(rows) == 84 and rows.error.isna().all() and rows.groupby(KEY).size().max() == 1
    s = json.loads(summary.read_text())
    assert s["plans"] == 84 and set(s["by_split"]) == {"valid_seen", "valid_unseen"}
    assert s["by_split"]["valid_seen"]["overall"]["success"] == round(float(rows[rows.split == "valid_seen"].success.mean()), 4)
    local = run_local(EvalConfig(data=str(prepared_sample), alfred=str(SAMPLE), layouts=str(LAYOUTS),
                                 checkpoint=str(tiny_checkpoint)), tmp_path, "local")
    dist = pd.concat([pd.read_parquet(f) for f in sorted((local.out / "samples").glob("*.parquet"))])
    a = rows.sort_values(KEY).reset_index(drop=True)[KEY + SAME]
    b = dist.sort_values(KEY).reset_index(drop=True)[KEY + SAME]
    pd.testing.assert_frame_equal(a, b, check_dtype=False)
