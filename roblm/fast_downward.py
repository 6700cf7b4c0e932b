"""Fast Downward on two PDDL texts, bounded in time and memory: the prebuilt planner of the up-fast-downward wheel,
run as its driver runs it. Every failure is a status (solved, unsolvable, timeout, memory, translator_error,
crash), never an exception: the baseline's solver and the expert of ALFWorld's game files both call it."""
from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

DEFAULT_SEARCH = "lazy_greedy([ff()], preferred=[ff()])"
# Fast Downward driver exit codes (driver/returncodes.py).
EXIT = {0: "solved", 1: "solved", 2: "solved", 3: "solved", 10: "unsolvable", 11: "unsolvable",
        12: "unsolvable", 20: "memory", 21: "timeout", 22: "memory", 23: "timeout", 24: "timeout",
        30: "translator_error", 31: "translator_error", 32: "crash", 33: "crash", 34: "crash", 35: "crash",
        36: "crash", 37: "crash",
        # a component killed by a signal: the driver exits 256 - signal; SIGXCPU is its CPU-time limit (a time-out
        # in the translator, say), SIGKILL the kernel's answer to its memory limit
        256 - 24: "timeout", 256 - 9: "memory"}


def driver() -> Path:
    """`fast-downward.py` of the up-fast-downward wheel (prebuilt search binary; nothing built from source)."""
    import up_fast_downward
    path = Path(up_fast_downward.__file__).parent / "downward" / "fast-downward.py"
    if not path.is_file():
        raise FileNotFoundError(f"{path} missing: install the up-fast-downward wheel")
    return path


@dataclass
class PlanResult:
    """One solve: status solved | unsolvable | timeout | memory | translator_error | crash, never an exception."""

    status: str
    seconds: float
    fd_plan: list[str] = field(default_factory=list)
    plan_text: str = ""
    message: str = ""
    problem: str = ""
    step_ids: list = field(default_factory=list)   # StepIds per high-level step: the instances FD chose

    @property
    def solved(self) -> bool:
        return self.status == "solved"


def solve(domain_text: str, problem_text: str, time_limit: float = 30.0, memory_mb: int = 4096,
          search: str = DEFAULT_SEARCH) -> PlanResult:
    """Run FD (translate + search) on PDDL texts within `time_limit` seconds and `memory_mb`."""
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="roblm-fd-") as tmp:
        d, p, plan = Path(tmp) / "domain.pddl", Path(tmp) / "problem.pddl", Path(tmp) / "plan"
        d.write_text(domain_text)
        p.write_text(problem_text)
        cmd = [sys.executable, str(driver()), "--plan-file", str(plan), "--overall-time-limit", f"{max(1, int(time_limit))}s",
               "--overall-memory-limit", f"{memory_mb}M", str(d), str(p), "--search", search]
        try:
            r = subprocess.run(cmd, cwd=tmp, capture_output=True, text=True, timeout=time_limit + 15,
                               env={**os.environ, "PYTHONHASHSEED": "0"})
        except subprocess.TimeoutExpired:
            return PlanResult("timeout", time.perf_counter() - t0, message=f"killed after {time_limit + 15:.0f}s")
        seconds = time.perf_counter() - t0
        status = EXIT.get(r.returncode, "crash")
        tail = "\n".join((r.stdout + r.stderr).strip().splitlines()[-6:])
        if status != "solved":
            return PlanResult(status, seconds, message=f"exit {r.returncode}: {tail}")
        if not plan.is_file():
            return PlanResult("crash", seconds, message=f"exit {r.returncode} but no plan file: {tail}")
        lines = [l.strip() for l in plan.read_text().splitlines() if l.strip().startswith("(")]
        return PlanResult("solved", seconds, lines, message="")
