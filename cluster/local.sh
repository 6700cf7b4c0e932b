#!/usr/bin/env bash
# Start a local Ray head (dashboard on 127.0.0.1 only) and optional extra workers, then submit jobs/eval.py.
#   cluster/local.sh start [--workers N]        start the head (+ N worker nodes on this machine)
#   cluster/local.sh submit -- <eval.py options>  ray job submit --working-dir . -- python jobs/eval.py ...
#   cluster/local.sh stop
set -euo pipefail
cd "$(dirname "$0")/.."
PORT="${RAY_PORT:-6379}"
DASH="${RAY_DASHBOARD_PORT:-8265}"
HOST="${RAY_DASHBOARD_HOST:-127.0.0.1}"   # only this machine reaches the dashboard unless you change it
CPUS="${RAY_NUM_CPUS:-$(nproc)}"
export RAY_ADDRESS_JOBS="http://127.0.0.1:${DASH}"

case "${1:-}" in
  start)
    shift
    # Ray >= 2.61 requires token authentication: make this machine's token once (~/.ray/auth_token, or the file
    # RAY_AUTH_TOKEN_PATH names); clients on this machine (ray job submit, jobs/eval.py) read it from there.
    ray get-auth-token --generate >/dev/null
    workers=0
    [[ "${1:-}" == "--workers" ]] && workers="$2"
    ray start --head --port "$PORT" --dashboard-host "$HOST" --dashboard-port "$DASH" --num-cpus "$CPUS" \
      --include-dashboard true --disable-usage-stats
    for ((i = 0; i < workers; i++)); do
      ray start --address "127.0.0.1:${PORT}" --num-cpus 1 --disable-usage-stats
    done
    ;;
  submit)
    shift
    [[ "${1:-}" == "--" ]] && shift
    commit="$(git rev-parse HEAD 2>/dev/null || echo unknown)"
    # The job runs in a copy of this folder: relative defaults are pinned to absolute paths here.
    alfred="$(realpath -m "${ROBLM_ALFRED:-../shared/alfred}")"
    env="{\"ROBLM_GIT_COMMIT\": \"$commit\", \"ROBLM_RESULTS\": \"$PWD/results\", \"ROBLM_DATA\": \"$PWD/results/demo/data\", \"ROBLM_ALFRED\": \"$alfred\"}"
    ray job submit --address "$RAY_ADDRESS_JOBS" --working-dir . \
      --runtime-env-json "{\"env_vars\": $env, \"excludes\": [\"results/\", \".git/\", \"benchmarks/results/\"]}" \
      -- python jobs/eval.py "$@"
    ;;
  stop)
    ray stop --force
    ;;
  *)
    echo "usage: $0 start [--workers N] | submit -- <jobs/eval.py options> | stop" >&2
    exit 2
    ;;
esac
