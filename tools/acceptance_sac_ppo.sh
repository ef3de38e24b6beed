#!/usr/bin/env bash
# Acceptance runs of SAC and PPO on Pendulum-v1 through the CLI, with the presets
# configs/Pendulum-v1.sac.toml (rl-baselines3-zoo: 20 000 steps, learning rate 1e-3) and
# configs/Pendulum-v1.ppo.toml (the zoo's PPO entry without gSDE, 2e5 steps). Per seed:
# `regulus train --env Pendulum-v1 --agent A --seed S --out DIR`, then
# `regulus eval --run DIR --json` (10 deterministic episodes). Prints a table of the mean
# return and the training seconds per seed, the median over the seeds, and whether it meets
# the target: SAC ≥ −200, PPO ≥ −250 (a random policy scores about −1200 … −1500).
#
# Usage: tools/acceptance_sac_ppo.sh [SEED ...]      (default seeds: 0 1 2)
#   AGENTS      which agents (default: "sac ppo")
#   OUT         where the run directories go (default: out/acceptance-sac-ppo, git-ignored;
#               earlier runs there are removed)
#   CARGO_TARGET_DIR is honoured.
# On one core of a 2-core machine: SAC ~2-4 min per seed ([256, 256] networks, 20 000
# updates), PPO ~1.5 min per seed.
set -euo pipefail
cd "$(dirname "$0")/.."
SEEDS=("$@")
[ ${#SEEDS[@]} -gt 0 ] || SEEDS=(0 1 2)
AGENTS=${AGENTS:-"sac ppo"}
OUT=${OUT:-out/acceptance-sac-ppo}

cargo build --release -q -p regulus-cli
target=$(cargo metadata --format-version 1 --no-deps \
    | python3 -c 'import json,sys; print(json.load(sys.stdin)["target_directory"])')
bin="$target/release/regulus"
echo "machine: $(lscpu | grep 'Model name' | sed 's/Model name: *//'), $(nproc) cores" >&2

status=0
for agent in $AGENTS; do
    case $agent in
        sac) target_return=-200 ;;
        ppo) target_return=-250 ;;
        *) echo "unknown agent $agent (sac or ppo)" >&2; exit 2 ;;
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
        printf '%6s %14.2f %10.1f\n' "$seed" "$mean" "$(echo "$end - $start" | bc)"
    done
    median=$(printf '%s\n' "${returns[@]}" | sort -g | python3 -c 'import sys; v=[float(l) for l in sys.stdin]; print(v[len(v)//2] if len(v)%2 else (v[len(v)//2-1]+v[len(v)//2])/2)')
    if python3 -c "import sys; sys.exit(0 if $median >= $target_return else 1)"; then
        verdict="meets"
    else
        verdict="MISSES"
        status=1
    fi
    printf '%6s %14.2f   %s the target %s\n' median "$median" "$verdict" "$target_return"
done
exit $status
