#!/usr/bin/env bash
# Acceptance runs of TD3, DDPG and DDPG with rank-based prioritized replay on Pendulum-v1
# through the CLI, with the presets configs/Pendulum-v1.td3.toml, configs/Pendulum-v1.ddpg.toml
# and configs/Pendulum-v1.ddpg-per.toml (rl-baselines3-zoo: 20 000 steps, 10 000 random warm-up
# steps, 200 updates after every 200-step episode, [400, 300] networks, batch 256, γ = 0.98,
# Gaussian exploration σ = 0.1). Per seed:
#   `regulus train --env Pendulum-v1 --agent A --seed S --out DIR`, then
#   `regulus eval --run DIR --json` (10 deterministic episodes).
# Prints the mean return and the training seconds per seed, the median over the seeds, and
# whether the median meets the target ≥ −200 (a random policy scores about −1200 … −1500).
#
# Usage: tools/acceptance_td3.sh [SEED ...]      (default seeds: 0 1 2)
#   AGENTS      which agents (default: "td3 ddpg ddpg-per")
#   OUT         where the run directories go (default: out/acceptance-td3, git-ignored;
#               earlier runs there are removed)
#   CARGO_TARGET_DIR is honoured.
# Cost: 10 000 updates of [400, 300] networks at batch 256 per seed; measured on the 2 shared
# cores of this machine class at load average 3–11: TD3 5–21 min, DDPG 3.5–5 min per seed.
set -euo pipefail
cd "$(dirname "$0")/.."
SEEDS=("$@")
[ ${#SEEDS[@]} -gt 0 ] || SEEDS=(0 1 2)
AGENTS=${AGENTS:-"td3 ddpg ddpg-per"}
OUT=${OUT:-out/acceptance-td3}
TARGET_RETURN=-200

cargo build --release -q -p regulus-cli
target=$(cargo metadata --format-version 1 --no-deps \
    | python3 -c 'import json,sys; print(json.load(sys.stdin)["target_directory"])')
bin="$target/release/regulus"
echo "machine: $(lscpu | grep 'Model name' | sed 's/Model name: *//'), $(nproc) cores, load $(cut -d' ' -f1-3 /proc/loadavg)" >&2

status=0
for agent in $AGENTS; do
    case $agent in
        td3 | ddpg | ddpg-per) ;;
        *) echo "unknown agent $agent (td3, ddpg or ddpg-per)" >&2; exit 2 ;;
    esac
    returns=()
    printf '\n%s on Pendulum-v1 (preset configs/Pendulum-v1.%s.toml)\n' "$agent" "$agent"
    printf '%6s %14s %10s\n' seed mean_return seconds
    for seed in "${SEEDS[@]}"; do
        dir="$OUT/$agent-seed$seed"
        rm -rf "$dir"
        mkdir -p "$(dirname "$dir")"
        start=$(date +%s.%N)
        "$bin" train --env Pendulum-v1 --agent "$agent" --seed "$seed" --out "$dir" --quiet >/dev/null
        end=$(date +%s.%N)
        mean=$("$bin" eval --run "$dir" --json | python3 -c 'import json,sys; print(json.load(sys.stdin)["mean_return"])')
        returns+=("$mean")
        printf '%6s %14.2f %10.1f\n' "$seed" "$mean" "$(python3 -c "print($end - $start)")"
    done
    median=$(printf '%s\n' "${returns[@]}" | python3 -c 'import sys; v=sorted(float(l) for l in sys.stdin); n=len(v); print(v[n//2] if n%2 else (v[n//2-1]+v[n//2])/2)')
    if python3 -c "import sys; sys.exit(0 if $median >= $TARGET_RETURN else 1)"; then
        verdict="meets"
    else
        verdict="MISSES"
        status=1
    fi
    printf '%6s %14.2f   %s the target %s\n' median "$median" "$verdict" "$TARGET_RETURN"
done
exit $status
