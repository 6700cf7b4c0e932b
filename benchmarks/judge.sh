#!/usr/bin/env bash
# Issue 33 (success as ALFRED's judge gives it): every figure of benchmarks/README.md's "ALFRED's judge" section.
# Usage: [CKPT=<roblm checkpoint>] bash benchmarks/judge.sh [BEFORE_COMMIT]   (default 6132b69, the commit before)
# Writes benchmarks/results/fidelity/{expert,check,fd}_*.json (ALFRED's judge, both reach modes) and
# benchmarks/results/receptacle_copies_{before,after}.json; run outputs go to $WORK (default results/judge).
set -euo pipefail
cd "$(dirname "$0")/.."
ROOT=$(pwd)
A=$(cd "${ROBLM_ALFRED:-../shared/alfred}" && pwd)
BEFORE=${1:-6132b69}
WORK=${WORK:-results/judge}
mkdir -p "$WORK"
# the whole archive, prepared by this code (its evidence.json spells each receptacle as the layout does)
[ -f "$WORK/data/valid_unseen.parquet" ] || roblm prepare --alfred "$A" --layouts "$A/layouts" --out "$WORK/data" --no-progress
# expert replay (words and ids), corruptions, Fast Downward (solved and simulated; the validator is left out)
REACHES="visible location" PARTS="expert check fd" FD_VALIDATE=0 ROBLM_DATA="$WORK/data" WORK="$WORK/out" \
  bash benchmarks/fidelity.sh
# roblm's verdicts against ALFRED's own env/tasks.py on every validation final state of the replays above
ROBLM_DATA="$WORK/data" python benchmarks/judge_differential.py
# receptacle copies in every scene of train + valid: this code, and the code before (a worktree of BEFORE with
# its own prepared evidence; the script runs inside it, so it imports that roblm)
ROBLM_DATA="$WORK/data" python benchmarks/receptacle_copies.py --label after
old="$ROOT/$WORK/before-$BEFORE"
[ -d "$old" ] || git worktree add -q "$old" "$BEFORE"
cd "$old"
run_old() { python -c "import sys; sys.path.insert(0, '.'); from roblm.cli import main; sys.exit(main())" "$@"; }
[ -f data/valid_unseen.parquet ] || run_old prepare --alfred "$A" --layouts "$A/layouts" --out data --no-progress
cp "$ROOT/benchmarks/receptacle_copies.py" benchmarks/
ROBLM_DATA=data ROBLM_ALFRED="$A" python -c "import runpy, sys; sys.path.insert(0, '.'); sys.argv = ['copies', '--label', 'before']
runpy.run_path('benchmarks/receptacle_copies.py', run_name='__main__')"
cp benchmarks/results/receptacle_copies_before.json "$ROOT/benchmarks/results/"
# one RobLM checkpoint (CKPT=<folder>, e.g. make demo's results/demo/model-none) scored by both codes: same plans
if [ -n "${CKPT:-}" ]; then
  CK=$(cd "$CKPT" && pwd)
  run_old evaluate --checkpoint "$CK" --data data --simulate --alfred "$A" --layouts "$A/layouts" \
    --out "$ROOT/$WORK/out/roblm_before" --no-progress --summary-json "$ROOT/benchmarks/results/judge_roblm_before.json" >/dev/null
  cd "$ROOT"
  roblm evaluate --checkpoint "$CK" --data "$WORK/data" --simulate --alfred "$A" --layouts "$A/layouts" \
    --out "$WORK/out/roblm_after" --no-progress --summary-json benchmarks/results/judge_roblm_after.json >/dev/null
fi
