"""The text format: `Goal [<SEP> Context] <BOS> Plan <EOS>`, plans as `0.GotoLocation(countertop) ...`."""
from __future__ import annotations

import re
from dataclasses import dataclass, field

from roblm.alfred.trajectories import HIGH_ACTIONS, Trajectory

SEP, BOS, EOS = "<SEP>", "<BOS>", "<EOS>"
ARITY = {a: 1 for a in HIGH_ACTIONS} | {"PutObject": 2}
_STEP = re.compile(r"(\d+)\s*\.\s*([A-Za-z]+)\s*\(([^()]*)\)")


@dataclass(frozen=True)
class PlanStep:
    action: str
    args: tuple[str, ...]

    def __str__(self) -> str:
        return f"{self.action}({','.join(self.args)})"


@dataclass(frozen=True)
class Plan:
    steps: tuple[PlanStep, ...]

    @classmethod
    def of(cls, traj: Trajectory) -> "Plan":
        """The ground-truth high-level plan of a trajectory (NoOp dropped)."""
        return cls(tuple(PlanStep(s.action, tuple(a.lower() for a in s.args)) for s in traj.steps))

    def text(self) -> str:
        return " ".join(f"{i}.{s}" for i, s in enumerate(self.steps))

    @property
    def actions(self) -> tuple[str, ...]:
        return tuple(s.action for s in self.steps)

    @property
    def arguments(self) -> tuple[tuple[str, ...], ...]:
        return tuple(s.args for s in self.steps)


@dataclass(frozen=True)
class ParsedPlan:
    """What could be read from a generation: the plan's steps, plus each piece that could not be read."""

    plan: Plan
    errors: tuple[str, ...] = field(default=())

    @property
    def ok(self) -> bool:
        return not self.errors and bool(self.plan.steps)


def parse_plan(text: str) -> ParsedPlan:
    """Parse model output into a plan; never raises. Text after `<EOS>` is ignored."""
    if not isinstance(text, str):
        return ParsedPlan(Plan(()), (f"not text: {type(text).__name__}",))
    body = text.split(BOS, 1)[-1].split(EOS, 1)[0]
    steps, errors, pos, expect = [], [], 0, 0
    for m in _STEP.finditer(body):
        gap = body[pos:m.start()].strip()
        if gap:
            errors.append(f"unreadable: {gap!r}")
        pos = m.end()
        num, action, raw_args = int(m.group(1)), m.group(2), m.group(3)
        args = tuple(a.strip().lower() for a in raw_args.split(",")) if raw_args.strip() else ()
        if num != expect:
            errors.append(f"step {expect}: numbered {num}")
        expect += 1
        if action not in ARITY:
            errors.append(f"step {num}: unknown action {action!r}")
            continue
        if len(args) != ARITY[action] or any(not a for a in args):
            errors.append(f"step {num}: {action} takes {ARITY[action]} argument(s), got {raw_args!r}")
            continue
        steps.append(PlanStep(action, args))
    tail = body[pos:].strip()
    if tail:
        errors.append(f"unreadable: {tail!r}")
    if not steps and not errors:
        errors.append("empty plan")
    return ParsedPlan(Plan(tuple(steps)), tuple(errors))


def prompt(goal: str, context: str = "") -> str:
    """The model's input: `Goal [<SEP> Context] <BOS>`."""
    goal = " ".join(goal.split())
    return f"{goal} {SEP} {context} {BOS}" if context else f"{goal} {BOS}"


def sample_text(goal: str, plan: Plan, context: str = "") -> str:
    """A training sample: `Goal [<SEP> Context] <BOS> Plan <EOS>`."""
    return f"{prompt(goal, context)} {plan.text()} {EOS}"


@dataclass(frozen=True)
class PlanAccuracy:
    action: bool      # the whole sequence of action names is right
    argument: bool    # the whole sequence of arguments is right
    full: bool        # both
    step_action: tuple[tuple[str, bool], ...]   # per ground-truth step: (action, predicted step equals it)


def plan_accuracy(pred: Plan, truth: Plan) -> PlanAccuracy:
    """The paper's accuracies of a predicted plan against the ground truth."""
    a = pred.actions == truth.actions
    g = pred.arguments == truth.arguments
    steps = tuple((t.action, i < len(pred.steps) and pred.steps[i] == t) for i, t in enumerate(truth.steps))
    return PlanAccuracy(a, g, a and g, steps)
