#!/usr/bin/env bash
# Every time the README gives, measured as a newcomer meets it: a fresh clone of HEAD, an empty cache, the
# README's two commands. Prints one line per measurement, with the date and the machine's core count.
#
#   benchmarks/fresh_clone.sh            setup, `make leaderboard` (quick) and `make test`
#   benchmarks/fresh_clone.sh --full     also `make leaderboard-full` cold, then again fully cached
#
# The clone and its caches live in a temporary directory that is removed at the end; the user's own
# ~/.cache/gmmcd is never read (XDG_CACHE_HOME points into the temporary directory, GMMCD_CACHE is unset).
# KEEP=1 keeps the temporary directory (its path is printed) for a look at the log.
set -euo pipefail
full=0
[ "${1:-}" = "--full" ] && full=1
repo=$(git -C "$(dirname "$0")/.." rev-parse --show-toplevel)
work=$(mktemp -d)
[ -n "${KEEP:-}" ] || trap 'rm -rf "$work"' EXIT  # KEEP=1: leave the clone for a look
git clone -q "$repo" "$work/gmmcd"
cd "$work/gmmcd"
export XDG_CACHE_HOME="$work/cache"
unset GMMCD_CACHE
commit=$(git rev-parse --short HEAD)
log="$work/log.txt"

timed() {  # timed LABEL COMMAND...: run it (output to the log), print its wall time
    local label=$1
    shift
    local start end
    start=$(date +%s.%N)
    if ! "$@" >>"$log" 2>&1; then
        tail -40 "$log" >&2
        echo "FAILED: $label" >&2
        exit 1
    fi
    end=$(date +%s.%N)
    printf '%-44s %8.1f s\n' "$label" "$(echo "$end - $start" | bc)"
}

[ -n "${KEEP:-}" ] && echo "kept: $work"
echo "fresh clone of $commit, $(date -u +%Y-%m-%d), $(nproc) cores, empty cache"
timed "make setup (venv and every extra)" make setup
timed "make leaderboard (quick), after setup" make leaderboard
timed "make test" make test
grep -E "passed|failed" "$log" | tail -1
if [ "$full" = 1 ]; then
    timed "make leaderboard-full, cold" make leaderboard-full
    grep -o "(rollouts .*)" "$log" | tail -1 | sed 's/^/    phases: /'
    timed "make leaderboard-full, fully cached" make leaderboard-full
    grep -o "(rollouts .*)" "$log" | tail -1 | sed 's/^/    phases: /'
fi
