#!/usr/bin/env bash
# make mutate: mutation testing with cosmic-ray in scratch copies of the repository.
#
#   mutation/run.sh BIN DIR [JOBS]
#
# BIN is the virtual environment's bin folder, DIR the scratch folder (recreated), JOBS the
# number of workers testing mutants side by side (default 2), each in its own copy. With
# MUTATE_RESUME=1 an existing DIR/session.sqlite is kept and only mutants without a result
# are run. MUTATE_MODULES="src/... src/..." mutates only those of mutation/cosmic-ray.toml's
# modules (a new session for modules changed since another's run; score.py adds sessions up). Prints the score per module and writes the survivors' diffs to DIR/survivors.txt.
set -euo pipefail
BIN=$(cd "$1" && pwd)
DIR=$2
JOBS=${3:-2}
ROOT=$(pwd)
export PATH="$BIN:$PATH" NUMBA_DISABLE_JIT=1

copy() {  # a scratch copy: sources to mutate, tests, and the untouched sources beside them
    rm -rf "$1" && mkdir -p "$1/pristine"
    cp -r "$ROOT/src" "$ROOT/tests" "$ROOT/examples" "$ROOT/mutation" "$ROOT/pyproject.toml" "$1/"
    cp -r "$ROOT/src" "$1/pristine/"
}

mkdir -p "$DIR"
DIR=$(cd "$DIR" && pwd)
SESSION="$DIR/session.sqlite"
copy "$DIR/main"
cd "$DIR/main"
if [ -n "${MUTATE_MODULES:-}" ]; then
    python - mutation/cosmic-ray.toml $MUTATE_MODULES <<'PY'
import re, sys
path, wanted = sys.argv[1], sys.argv[2:]
text = open(path).read()
listed = re.search(r"module-path = \[(.*?)\]", text, re.S)
known = re.findall(r'"([^"]+)"', listed.group(1))
unknown = [m for m in wanted if m not in known]
if unknown:
    sys.exit(f"MUTATE_MODULES: not in mutation/cosmic-ray.toml: {' '.join(unknown)}")
paths = "".join(f'\n    "{m}",' for m in wanted)
open(path, "w").write(text[: listed.start()] + f"module-path = [{paths}\n]" + text[listed.end() :])
PY
fi
if [ "${MUTATE_RESUME:-0}" != 1 ] || [ ! -f "$SESSION" ]; then
    rm -f "$SESSION"
    cosmic-ray init mutation/cosmic-ray.toml "$SESSION"
    cr-filter-operators "$SESSION" mutation/cosmic-ray.toml
    python mutation/filter_flags.py "$SESSION"  # @njit(...)'s flags change no result
fi
cosmic-ray baseline mutation/cosmic-ray.toml

config=mutation/cosmic-ray.toml
pids=()
trap 'for p in "${pids[@]}"; do kill "$p" 2>/dev/null || true; done' EXIT
export MUTATE_SERVER="$DIR/tests.sock"
rm -f "$MUTATE_SERVER"
python mutation/server.py "$MUTATE_SERVER" >"$DIR/server.log" 2>&1 &
pids+=($!)
if [ "$JOBS" -gt 1 ]; then
    base=$((20000 + $$ % 20000))
    urls=""
    for k in $(seq 1 "$JOBS"); do
        copy "$DIR/worker$k"
        (cd "$DIR/worker$k" && exec cosmic-ray http-worker --port $((base + k)) \
            >"$DIR/worker$k.log" 2>&1) &
        pids+=($!)
        urls="$urls'http://localhost:$((base + k))', "
    done
    config="$DIR/exec.toml"
    sed 's/^name = "local"/name = "http"/' mutation/cosmic-ray.toml >"$config"
    printf '\n[cosmic-ray.distributor.http]\nworker-urls = [%s]\n' "$urls" >>"$config"
fi
for _ in $(seq 60); do [ -S "$MUTATE_SERVER" ] && break; sleep 1; done
sleep 3  # the workers start listening
cosmic-ray exec "$config" "$SESSION"
cd "$ROOT"
"$BIN/python" mutation/score.py "$SESSION" --survivors "$DIR/survivors.txt"
