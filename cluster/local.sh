#!/usr/bin/env bash
# Start a local Ray head (dashboard on 127.0.0.1 only) and optional extra workers, then submit jobs/eval.py.
#   cluster/local.sh start [--workers N]        start the head (+ N worker nodes on this machine, each a raylet
#                                               with its own RAY_WORKER_CPUS CPUs; the head then keeps
#                                               RAY_HEAD_CPUS, default 0, so that actors run on the workers)
#   cluster/local.sh submit -- <eval.py options>  ray job submit --working-dir . -- python jobs/eval.py ...
#   cluster/local.sh kill-worker K               stop worker node K (0-based) as a failing machine would (SIGKILL)
#   cluster/local.sh stop
set -euo pipefail
cd "$(dirname "$0")/.."
PORT="${RAY_PORT:-6379}"
DASH="${RAY_DASHBOARD_PORT:-8265}"
HOST="${RAY_DASHBOARD_HOST:-127.0.0.1}"   # only this machine reaches the dashboard unless you change it
CPUS="${RAY_NUM_CPUS:-$(nproc)}"
WORKER_PORT0="${RAY_WORKER_PORT0:-$((PORT + 100))}"   # worker node K's node-manager port: WORKER_PORT0 + K
export RAY_ADDRESS_JOBS="http://127.0.0.1:${DASH}"

case "${1:-}" in
  start)
    shift
    # Ray >= 2.61 requires token authentication: make this machine's token once (~/.ray/auth_token, or the file
    # RAY_AUTH_TOKEN_PATH names); clients on this machine (ray job submit, jobs/eval.py) read it from there.
    if [[ -n "${RAY_AUTH_TOKEN_PATH:-}" && ! -s "$RAY_AUTH_TOKEN_PATH" ]]; then   # ray does not create that file
      (umask 077; python3 -c "import secrets; print(secrets.token_hex(32), end='')" > "$RAY_AUTH_TOKEN_PATH")
    else
      ray get-auth-token --generate >/dev/null
    fi
    workers=0
    [[ "${1:-}" == "--workers" ]] && workers="$2"
    head_cpus="$CPUS"
    (( workers > 0 )) && head_cpus="${RAY_HEAD_CPUS:-0}"
    ray start --head --port "$PORT" --dashboard-host "$HOST" --dashboard-port "$DASH" --num-cpus "$head_cpus" \
      --include-dashboard true --disable-usage-stats
    for ((i = 0; i < workers; i++)); do
      # a fixed node-manager port per worker names its raylet, for kill-worker
      ray start --address "127.0.0.1:${PORT}" --num-cpus "${RAY_WORKER_CPUS:-1}" --disable-usage-stats \
        --node-manager-port "$((WORKER_PORT0 + i))"
    done
    ;;
  kill-worker)
    pid="$(pgrep -f -- "raylet.*--node_manager_port=$((WORKER_PORT0 + ${2:?worker index}))( |$)" || true)"
    [[ -n "$pid" ]] || { echo "cluster/local.sh: no worker node $2 (node manager port $((WORKER_PORT0 + $2)))" >&2; exit 2; }
    # a failing machine takes every process with it: the raylet's workers (its actors, which would otherwise go
    # on answering direct calls with their raylet gone) and agents first, then the raylet
    pkill -9 -P "$pid" 2>/dev/null || true
    kill -9 $pid
    ;;
  submit)
    shift
    python3 - "$DASH" 2>/dev/null <<'PY' || { echo "cluster/local.sh: no Ray head answers on 127.0.0.1:$DASH (start one: cluster/local.sh start)" >&2; exit 2; }
import socket, sys
socket.create_connection(("127.0.0.1", int(sys.argv[1])), timeout=2).close()
PY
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
    echo "cluster/local.sh: unknown command '${1:-}' (usage: cluster/local.sh start [--workers N] | submit -- <jobs/eval.py options> | kill-worker K | stop)" >&2
    exit 2
    ;;
esac
