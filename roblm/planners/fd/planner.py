"""The Fast Downward planner: a PDDL problem per trajectory, solved under a time limit, optionally validated."""
from __future__ import annotations

from collections import Counter

from roblm.planners.base import Planned, Planner
from roblm.planners.fd.pddl import fd_domain
from roblm.planners.fd.solver import find_domain, solve_trajectory
from roblm.planners.fd.validate import validate_plan
from roblm.sim.grounding import for_reach


class FDPlanner(Planner):
    """One solve per trajectory (its annotations share it); the instances FD chose go with the plan."""

    name = "fd"

    @classmethod
    def needs_world(cls, cfg) -> bool:
        return True

    def __init__(self, cfg, world=None):
        super().__init__(cfg, world)
        self.domain = cfg.fd_domain or find_domain(cfg.alfred)
        self.solved: dict = {}

    def plan(self, rows: list[dict]) -> list[Planned]:
        out = []
        for r in rows:
            key = (r["split"], r["trial_id"])
            if key not in self.solved:
                self.solved[key] = self._solve(r)
            out.append(self.solved[key])
        return out

    def _solve(self, row: dict) -> Planned:
        traj = self.world.trajectory(row["split"], row["trial_id"])
        res = solve_trajectory(self.world.scene(row["split"], row["trial_id"]), traj, self.world.builder.types,
                               self.domain, self.cfg.fd_time_limit, search=self.cfg.fd_search)
        fields = {"fd_status": res.status, "fd_message": res.message[-2000:], "fd_plan": list(res.fd_plan)}
        if not res.solved:
            return Planned([res.plan_text], res.seconds, None, fields, failure=res.status)
        if self.cfg.fd_validate and row.get("validate", True):
            ok, msg = validate_plan(fd_domain(self.domain), res.problem, res.fd_plan)
            fields |= {"validator_valid": ok, "validator_message": msg}
        # FD's instances, with its GotoLocation poses dropped under `visible` (a PDDL location's one pose may not
        # show the object; the grounding finds where to stand)
        return Planned([res.plan_text], res.seconds, for_reach(res.step_ids, self.cfg.reach), fields)

    summary_columns = ("fd_status", "fd_message", "validator_valid", "validator_message", "generated")

    @staticmethod
    def summarize(df, cfg=None) -> dict:
        """Solved share, what solved plans reach in simulation, time per problem, the validator's verdicts."""
        import numpy as np
        if "fd_status" not in df or df.empty:
            return {}
        per = df.drop_duplicates(["split", "trial_id"])    # one problem per trajectory
        solved = per[per.fd_status == "solved"]
        secs = per.gen_seconds.dropna().to_numpy(dtype=float)
        checked = solved[solved.validator_valid.notna()]
        agree = checked.validator_valid.astype(bool) == checked.success.fillna(False).astype(bool)
        rec = lambda d, cols: d[cols].to_dict("records")
        return {
            "problems": len(per), "status": dict(Counter(per.fd_status.fillna("error"))),
            "solved_rate": round(len(solved) / len(per), 4),
            "solved_reach_goal": round(float(solved.success.fillna(False).mean()), 4) if len(solved) else None,
            "seconds_mean": round(float(secs.mean()), 3) if len(secs) else None,
            "seconds_p95": round(float(np.percentile(secs, 95)), 3) if len(secs) else None,
            "validator_checked": len(checked), "validator_valid": int(checked.validator_valid.astype(bool).sum()),
            "validator_simulator_agreement": round(float(agree.mean()), 4) if len(checked) else None,
            "validator_no_verdict": rec(solved[solved.validator_message.notna() & solved.validator_valid.isna()],
                                        ["trial_id", "task_type", "validator_message"]),
            "not_solved": [{"trial_id": r.trial_id, "task": r.task, "status": r.fd_status,
                            "message": (r.fd_message or "")[-300:]} for r in per[per.fd_status != "solved"].itertuples()],
            "sim_failures": rec(solved[~solved.success.fillna(False).astype(bool)],
                                ["trial_id", "task", "failure_reason", "generated"]),
            "disagreements": rec(checked[~agree], ["trial_id", "task", "validator_message", "failure_reason"]),
        }
