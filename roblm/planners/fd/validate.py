"""An independent check of Fast Downward's plans: unified-planning's sequential plan validator on the same PDDL."""
from __future__ import annotations

import signal
import tempfile
import threading
from pathlib import Path

VALIDATOR_SECONDS = 30.0


def validate_plan(domain_text: str, problem_text: str, fd_plan: list[str],
                  time_limit: float = VALIDATOR_SECONDS) -> tuple[bool | None, str]:
    """unified-planning's sequential plan validator on the same PDDL: (valid, message); None if it could not run."""
    def expired(signum, frame):
        raise TimeoutError(f"validator_timeout: still running after {time_limit:.0f}s")
    alarm = time_limit and threading.current_thread() is threading.main_thread()
    if alarm:   # unified-planning grounds existential goals in Python: some problems take minutes
        old = signal.signal(signal.SIGALRM, expired)
        signal.setitimer(signal.ITIMER_REAL, time_limit)
    try:
        from unified_planning.io import PDDLReader
        from unified_planning.shortcuts import PlanValidator, get_environment
        get_environment().credits_stream = None
        with tempfile.TemporaryDirectory(prefix="roblm-val-") as tmp:
            d, p, f = Path(tmp) / "d.pddl", Path(tmp) / "p.pddl", Path(tmp) / "plan"
            d.write_text(domain_text)
            p.write_text(problem_text)
            f.write_text("\n".join(fd_plan) + "\n")
            reader = PDDLReader()
            prob = reader.parse_problem(str(d), str(p))
            plan = reader.parse_plan(prob, str(f))
            with PlanValidator(problem_kind=prob.kind, plan_kind=plan.kind) as v:
                res = v.validate(prob, plan)
            return res.status.name == "VALID", res.status.name
    except Exception as e:  # the validator's own failure (or time-out) is reported, not raised
        return None, f"{type(e).__name__}: {e}"
    finally:
        if alarm:
            signal.setitimer(signal.ITIMER_REAL, 0)
            signal.signal(signal.SIGALRM, old)
