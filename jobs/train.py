"""Training as a Ray job: `ray job submit --working-dir . -- python jobs/train.py --data DIR --out CKPT ...`.

The options are `roblm train`'s (see `python jobs/train.py --help`); on a GPU node the model trains on CUDA.
Under `ray job submit` the entry point runs on the head node; pass `--entrypoint-num-gpus 1` to place it on a
GPU worker.
"""
from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # the working dir Ray ships holds roblm/


def main(argv: list[str] | None = None) -> int:
    from roblm.cli import main as roblm_main
    return roblm_main(["train", *(sys.argv[1:] if argv is None else argv)], prog="jobs/train.py")


if __name__ == "__main__":
    sys.exit(main())
