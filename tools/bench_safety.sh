#!/usr/bin/env bash
# The safety filters' cost: ns per filtered step for each plant and filter (criterion,
# crates/regulus/benches/safety.rs), then the training slowdown a shield causes, as the ratio
# of TD3's wall time on cartpole-balance with and without it (10k steps, 2×64, one thread),
# the two sides alternated REPS times in the same run.
#
# Usage: tools/bench_safety.sh        REPS (default 3) alternations per shield
set -euo pipefail
cd "$(dirname "$0")/.."
REPS=${REPS:-3}

echo "machine: $(lscpu | grep 'Model name' | sed 's/Model name: *//'), load $(cut -d' ' -f1-3 /proc/loadavg)"
cargo bench -p regulus --bench safety -- --noplot 2>&1 | grep -E "^safety/|time:" | paste - - | awk '{print $1, $5, $6}'
cargo build --release -q -p regulus-cli
bin=target/release/regulus
scratch=$(mktemp -d)
trap 'rm -rf "$scratch"' EXIT
train() { # $1: label, $2...: extra --set
    local label=$1; shift
    local start end
    start=$(date +%s.%N)
    RAYON_NUM_THREADS=1 "$bin" train --env cartpole-balance --agent td3 --quiet --steps 10000 \
        --set 'td3.hidden=[64, 64]' --set td3.batch_size=128 --set loop.eval_every=0 \
        --set loop.checkpoint_every=0 "$@" --out "$scratch/$label.$RANDOM" > /dev/null
    end=$(date +%s.%N)
    echo "$end - $start" | bc
}
for shield in cbf lqr; do
    plain=(); shielded=()
    for _ in $(seq "$REPS"); do
        plain+=("$(train plain)")
        shielded+=("$(train "$shield" --set "env_config.shield.kind=\"$shield\"")")
    done
    python3 - "$shield" "${plain[*]}" "${shielded[*]}" <<'PY'
import statistics, sys
shield, plain, shielded = sys.argv[1], [float(v) for v in sys.argv[2].split()], [float(v) for v in sys.argv[3].split()]
p, s = statistics.median(plain), statistics.median(shielded)
print(f"TD3 10k steps, no shield {p:.2f} s, {shield} shield {s:.2f} s (medians of {len(plain)}): slowdown {s / p:.2f}x")
PY
done
