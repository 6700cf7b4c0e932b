#!/usr/bin/env bash
# Task success under both reach modes: expert replay, corrupted plans, Fast Downward, RobLM models (issue 11).
# Usage: ROBLM_DATA=<roblm prepare out> CKPT_NONE=<no-context ckpt> CKPT_SG=<scene-graph ckpt> bash benchmarks/fidelity.sh
# (PARTS="check expert fd models" and REACHES="visible location" choose what runs; FD_VALIDATE=N checks the first N
# Fast Downward plans of each task type with unified-planning's validator, 0 none; GOAL_RULES=alfred|exact).
# Writes benchmarks/results/fidelity/*.json (summaries) and *.md (corruption tables); run outputs go to $WORK.
set -euo pipefail
cd "$(dirname "$0")/.."
A=${ROBLM_ALFRED:-../shared/alfred}
D=${ROBLM_DATA:?set ROBLM_DATA to a roblm prepare output folder}
OUT=benchmarks/results/fidelity
WORK=${WORK:-/tmp/roblm-fidelity}
PARTS=${PARTS:-check expert fd models}
REACHES=${REACHES:-visible location}
FD_VALIDATE=${FD_VALIDATE:-10}
RULES="--goal-rules ${GOAL_RULES:-alfred}"
mkdir -p "$OUT" "$WORK"
for reach in $REACHES; do
  if [[ " $PARTS " == *" check "* ]]; then
    roblm check-simulator --alfred "$A" --data "$D" --reach $reach $RULES --no-progress \
      --summary-json "$OUT/check_$reach.json" > "$OUT/check_$reach.md" || true   # exit 1: a bound exceeded
  fi
  if [[ " $PARTS " == *" expert "* ]]; then
    roblm simulate --alfred "$A" --data "$D" --reach $reach $RULES --out "$WORK/expert_words_$reach" --no-progress \
      --summary-json "$OUT/expert_words_$reach.json" > /dev/null
    roblm simulate --alfred "$A" --data "$D" --reach $reach $RULES --use-ids --out "$WORK/expert_ids_$reach" --no-progress \
      --summary-json "$OUT/expert_ids_$reach.json" > /dev/null
  fi
  if [[ " $PARTS " == *" fd "* ]]; then
    validate=$([ "$FD_VALIDATE" -gt 0 ] && echo "--validate-per-type $FD_VALIDATE" || true)
    roblm baseline --alfred "$A" --data "$D" --reach $reach $RULES --workers 2 $validate \
      --out "$WORK/fd_$reach" --no-progress --summary-json "$OUT/fd_$reach.json" > /dev/null
  fi
  if [[ " $PARTS " == *" models "* ]]; then
    for m in none sg; do
      ck=$([ $m = none ] && echo "${CKPT_NONE:?}" || echo "${CKPT_SG:?}")
      for dec in greedy constrained sample; do
        flags=$([ $dec = constrained ] && echo "--decoding greedy --constrained" || echo "--decoding $dec")
        roblm evaluate --checkpoint "$ck" --data "$D" $flags --simulate --reach $reach $RULES --alfred "$A" \
          --out "$WORK/${m}_${dec}_$reach" --no-progress --summary-json "$OUT/${m}_${dec}_$reach.json" > /dev/null
      done
    done
  fi
done
