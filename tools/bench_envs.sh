#!/usr/bin/env bash
# Steps/s of regulus's Gymnasium ports (Pendulum-v1, CartPole-v1; single env, single thread)
# next to Gymnasium's own envs (tools/bench_envs_gymnasium.py, single process), on the same
# machine in the same run; prints both and the ratio.
#
# Usage: tools/bench_envs.sh [ROUNDS]       (default 3 rounds)
#   PYTHON   a Python with gymnasium and numpy (default: python3)
#   CARGO_TARGET_DIR is honoured.
#
# The two sides run back to back, alternating, ROUNDS times, so that drifting machine load hits
# both alike; each side reports its best. regulus: crates/regulus/examples/env_throughput.rs
# (best of 5 bursts of >= 0.5 s, std::time::Instant). Gymnasium: best of 3 repeats of 50,000
# steps, with gymnasium.make (the usual wrappers) and with .unwrapped. Both sides step a fixed
# pre-drawn random action sequence and reset when an episode ends. The Python script drops
# OPENBLAS_CORETYPE / OPENBLAS_L2_SIZE from its environment if they are set (they slow numpy
# on this machine). The full per-env criterion bench is `cargo bench --bench envs`.
set -euo pipefail
cd "$(dirname "$0")/.."
PYTHON=${PYTHON:-python3}
ROUNDS=${1:-3}
IDS=(Pendulum-v1 CartPole-v1)

echo "machine: $(lscpu | grep 'Model name' | sed 's/Model name: *//'), $(nproc) cores"
cargo build --release -q -p regulus --example env_throughput
target=$(cargo metadata --format-version 1 --no-deps | "$PYTHON" -c 'import json,sys; print(json.load(sys.stdin)["target_directory"])')
bin="$target/release/examples/env_throughput"

results=$(mktemp)
trap 'rm -f "$results"' EXIT
for round in $(seq 1 "$ROUNDS"); do
    echo "round $round/$ROUNDS ..." >&2
    "$PYTHON" tools/bench_envs_gymnasium.py --json --steps 50000 --repeat 3 "${IDS[@]}" \
        | sed 's/^/gym /' >>"$results"
    for id in "${IDS[@]}"; do
        "$bin" "$id" --bursts 5 --burst-s 0.5 | sed 's/^/rust /' >>"$results"
    done
done

RESULTS="$results" "$PYTHON" - <<'PY'
import json, os
rust, gym, make, raw, versions = {}, {}, {}, {}, None
with open(os.environ["RESULTS"]) as f:
    for line in f:
        side, _, text = line.partition(" ")
        r = json.loads(text)
        if side == "rust":
            rust[r["env"]] = max(rust.get(r["env"], 0.0), r["steps_per_s"])
        else:
            versions = (r["gymnasium"], r["numpy"], r["python"])
            for env_id, e in r["envs"].items():
                make[env_id] = max(make.get(env_id, 0.0), e["make"]["steps_per_s"])
                raw[env_id] = max(raw.get(env_id, 0.0), e["unwrapped"]["steps_per_s"])
print(f"\nGymnasium {versions[0]}, numpy {versions[1]}, Python {versions[2]}; best of each side")
print(f"| env | regulus steps/s | Gymnasium (gym.make) steps/s | ratio | Gymnasium .unwrapped steps/s | ratio |")
print(f"|---|---:|---:|---:|---:|---:|")
for env_id in rust:
    r, m, u = rust[env_id], make[env_id], raw[env_id]
    print(f"| {env_id} | {r:,.0f} | {m:,.0f} | {r / m:,.0f}x | {u:,.0f} | {r / u:,.0f}x |")
print("ratio = regulus steps/s / Gymnasium steps/s, one core each")
PY
