#!/usr/bin/env bash
# The suite under load: runs `make test` (or the command given after --) twice, each time while two
# CPU-bound processes of this script's own share the cores, and prints both results.
#
#   scripts/stress_test.sh                         # make test, twice, under 2 busy processes
#   scripts/stress_test.sh -- scripts/with_env.sh python -m pytest test/nodes -q
#
# Environment: STRESS_RUNS (2), STRESS_LOAD (busy processes, 2), STRESS_SECONDS (the bound of each busy
# process, 1800 s: it ends by itself even if this script is killed with SIGKILL). The busy processes are
# ended by their own process ids after each run and on any exit of this script (trap); nothing else is
# touched. Exit status: 0 when every run passed, 1 otherwise. Each run's output is kept in
# log/stress/run_<n>.log.
set -u

runs=${STRESS_RUNS:-2}
load=${STRESS_LOAD:-2}
bound=${STRESS_SECONDS:-1800}
if [ "${1:-}" = "--" ]; then
    shift
fi
if [ "$#" -eq 0 ]; then
    set -- make test
fi

root=$(cd "$(dirname "$0")/.." && pwd)
logs="$root/log/stress"
mkdir -p "$logs"
python=$(command -v python3 || command -v python)

busy=()
command_pid=""
stop_command() {  # the run under test, with every process it started (its own session)
    if [ -n "$command_pid" ]; then
        kill -INT -- "-$command_pid" 2>/dev/null
        sleep 5
        kill -KILL -- "-$command_pid" 2>/dev/null
        wait "$command_pid" 2>/dev/null
        command_pid=""
    fi
}
stop_busy() {
    local pid
    for pid in "${busy[@]}"; do
        kill "$pid" 2>/dev/null  # timeout passes the signal on to its busy loop
    done
    for pid in "${busy[@]}"; do
        wait "$pid" 2>/dev/null
    done
    busy=()
}
trap stop_busy EXIT
trap 'stop_command; stop_busy; exit 130' INT TERM

results=()
failed=0
for run in $(seq 1 "$runs"); do
    for _ in $(seq 1 "$load"); do
        timeout "$bound" "$python" -c 'while True: pass' &
        busy+=("$!")
    done
    echo "stress run $run/$runs: $* (with $load busy processes: ${busy[*]})"
    started=$(date +%s)
    # in a session of its own and waited for in the background, so that a signal to this script is
    # handled at once (bash runs traps only between foreground commands)
    (cd "$root" && exec setsid "$@") > "$logs/run_$run.log" 2>&1 &
    command_pid=$!
    wait "$command_pid"
    status=$?
    command_pid=""
    seconds=$(( $(date +%s) - started ))
    stop_busy
    summary=$(grep -E '(passed|failed|error)' "$logs/run_$run.log" | tail -n 1)
    if [ "$status" -eq 0 ]; then
        results+=("run $run: passed in ${seconds} s: ${summary}")
    else
        failed=1
        results+=("run $run: FAILED (exit $status) in ${seconds} s: ${summary} (log: $logs/run_$run.log)")
    fi
    echo "  ${results[-1]}"
done

echo "stress test: $* under $load busy processes"
printf '  %s\n' "${results[@]}"
exit "$failed"
