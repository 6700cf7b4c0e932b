#!/usr/bin/env bash
# Issue 26's measurements in one go, one after the other on a quiet machine: the sweep against twelve jobs, the
# growth from 1k to 100k rows, Ray Data against the shard scheduler (each writes benchmarks/results/<name>.json).
set -euo pipefail
cd "$(dirname "$0")/.."
export PYTHONPATH="$PWD${PYTHONPATH:+:$PYTHONPATH}"
for bench in sweep_bench growth ray_data_bench; do
  echo "== $bench $(date -u +%H:%M:%S)"
  python "benchmarks/$bench.py"
done
echo "== done $(date -u +%H:%M:%S)"
