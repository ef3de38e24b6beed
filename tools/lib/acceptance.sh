# Helpers sourced by the tools/acceptance_*.sh scripts: build and locate the CLI, describe the
# machine, and the few statistics their tables print. Needs python3 (standard library only).

# Builds the release CLI and sets $bin to it; CARGO_TARGET_DIR is honoured.
build_regulus() {
    cargo build --release -q -p regulus-cli
    local target
    target=$(cargo metadata --format-version 1 --no-deps \
        | python3 -c 'import json,sys; print(json.load(sys.stdin)["target_directory"])')
    bin="$target/release/regulus"
}

# One line on stderr: processor, cores and load, the context every timing needs.
print_machine() {
    echo "machine: $(lscpu | grep 'Model name' | sed 's/Model name: *//'), $(nproc) cores, load $(cut -d' ' -f1-3 /proc/loadavg)" >&2
}

# `train_and_eval DIR ENV AGENT SEED [EVAL FLAG ...]`: trains the preset of (ENV, AGENT) into a
# fresh DIR (its log in DIR.log, its seconds in DIR.seconds), then writes `regulus eval --json`
# with the given flags to DIR.eval.json. $TRAIN_FLAGS (e.g. "--steps 2000", to try a script out
# quickly) is passed on to `regulus train`.
train_and_eval() {
    local dir=$1 env=$2 agent=$3 seed=$4
    shift 4
    rm -rf "$dir" "$dir".*
    mkdir -p "$(dirname "$dir")"
    local start=$SECONDS
    "$bin" train --env "$env" --agent "$agent" --seed "$seed" --out "$dir" --quiet \
        ${TRAIN_FLAGS:-} >"$dir.log" 2>&1
    echo $((SECONDS - start)) >"$dir.seconds"
    "$bin" eval --run "$dir" --json "$@" >"$dir.eval.json"
}

# `json_field FILE KEY`: one top-level number of a JSON file.
json_field() {
    python3 -c 'import json,sys; print(json.load(open(sys.argv[1]))[sys.argv[2]])' "$1" "$2"
}

# `median X ...`: the median of the numbers given.
median() {
    python3 -c 'import statistics,sys; print(statistics.median(float(x) for x in sys.argv[1:]))' "$@"
}

# `at_least X Y`: succeeds when X ≥ Y.
at_least() {
    python3 -c 'import sys; sys.exit(0 if float(sys.argv[1]) >= float(sys.argv[2]) else 1)' "$1" "$2"
}

# `held_upright CSV COLUMN [balance]`: reads a `regulus simulate --out` trajectory and prints
# "held <max |angle|>" when the episode did not terminate and |COLUMN| ≤ 0.2 rad over the last
# 10 % of its steps, else "missed <max |angle|>" — the study's own test of "upright and held"
# (study/swingup.rs). The angle is wrapped to (−π, π], so a swung-up pole that turned over once
# and stands counts as upright; with `balance`, the pole must also stay within 90° of upright
# at every step (a pole that falls over and comes round again has not been balanced).
held_upright() {
    python3 - "$1" "$2" "${3:-}" <<'PY'
import csv, math, sys
path, column, mode = sys.argv[1:]
rows = list(csv.DictReader(open(path)))
angles = [float(r[column]) for r in rows]
wrap = lambda a: math.atan2(math.sin(a), math.cos(a))
tail = angles[len(angles) - max(1, math.ceil(len(angles) * 0.1)):]
worst = max(abs(wrap(a)) for a in tail)
held = worst <= 0.2 and rows[-1]["terminated"] == "false"
if mode == "balance":
    held = held and all(abs(wrap(a)) <= math.pi / 2 for a in angles)
print(f"{'held' if held else 'missed'} {worst:.3f}")
PY
}
