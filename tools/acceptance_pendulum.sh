#!/usr/bin/env bash
# Acceptance runs on Pendulum-v1 through the CLI, each agent with its preset
# configs/Pendulum-v1.<agent>.toml (rl-baselines3-zoo's hyperparameters):
#   td3, ddpg, ddpg-per  20 000 steps, 10 000 random warm-up steps, [400, 300], batch 256,
#                        γ 0.98, Gaussian exploration σ 0.1            target ≥ −200
#   sac                  20 000 steps, lr 1e-3, [256, 256]              target ≥ −200
#   ppo                  200 000 steps (the zoo's entry without gSDE)   target ≥ −250
# Per seed: `regulus train --env Pendulum-v1 --agent A --seed S --out DIR`, then
# `regulus eval --run DIR --json` (10 deterministic episodes). Prints per agent the mean return
# and training seconds per seed, the median over the seeds and whether it meets the target
# (a random policy scores about −1200 … −1500). Exit status 1 when a median misses.
#
# Usage: tools/acceptance_pendulum.sh [SEED ...]      (default seeds: 0 1 2)
#   AGENTS   which agents (default: "td3 ddpg ddpg-per sac ppo")
#   OUT      where the run directories go (default: out/acceptance-pendulum; earlier runs of
#            the same agent and seed there are removed)
#   TRAIN_FLAGS  extra flags for `regulus train` (e.g. "--steps 2000" to try the script out)
#   CARGO_TARGET_DIR is honoured.
# Cost per seed on one core of this machine class: TD3 ~3–5 min, DDPG and DDPG-PER ~2–3 min,
# SAC ~2–4 min, PPO ~1.5 min.
set -euo pipefail
cd "$(dirname "$0")/.."
source tools/lib/acceptance.sh
SEEDS=("$@")
[ ${#SEEDS[@]} -gt 0 ] || SEEDS=(0 1 2)
AGENTS=${AGENTS:-"td3 ddpg ddpg-per sac ppo"}
OUT=${OUT:-out/acceptance-pendulum}

build_regulus
print_machine
status=0
for agent in $AGENTS; do
    case $agent in
        td3 | ddpg | ddpg-per | sac) target_return=-200 ;;
        ppo) target_return=-250 ;;
        *) echo "unknown agent $agent (td3, ddpg, ddpg-per, sac or ppo)" >&2; exit 2 ;;
    esac
    printf '\n%s on Pendulum-v1 (preset configs/Pendulum-v1.%s.toml)\n' "$agent" "$agent"
    printf '%6s %14s %10s\n' seed mean_return seconds
    returns=()
    for seed in "${SEEDS[@]}"; do
        dir="$OUT/$agent-seed$seed"
        train_and_eval "$dir" Pendulum-v1 "$agent" "$seed"
        mean=$(json_field "$dir.eval.json" mean_return)
        returns+=("$mean")
        printf '%6s %14.2f %10s\n' "$seed" "$mean" "$(cat "$dir.seconds")"
    done
    med=$(median "${returns[@]}")
    if at_least "$med" "$target_return"; then verdict=meets; else verdict=MISSES; status=1; fi
    printf '%6s %14.2f   %s the target %s\n' median "$med" "$verdict" "$target_return"
done
exit $status
