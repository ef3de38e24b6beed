#!/usr/bin/env bash
# Acceptance runs of the policy-gradient family beside PPO, through the CLI, each with its
# preset in configs/:
#   a2c        CartPole-v1   500 000 steps, the zoo's hyperparameters     target 500
#   a2c        Pendulum-v1   1 000 000 steps, the zoo's (gSDE included)   target ≥ −250
#   reinforce  CartPole-v1   500 000 steps, value baseline                target ≥ 475
#   reinforce  CartPole-v1   the same without the baseline                recorded
#                            (--set reinforce.baseline="none")
#   qac        CartPole-v1   500 000 steps, the slides' simple actor-critic   target ≥ 195
# Per seed: `regulus train --env ENV --agent A --seed S --out DIR`, then `regulus eval --run DIR
# --json` (10 deterministic episodes). Prints per row the mean return and training seconds per
# seed, the median over the seeds and whether it meets the target; the learning curves are in
# each run's evaluations.csv (10 episodes every 10 000 or 20 000 steps). Exit status 1 when a
# median misses.
#
# Usage: tools/acceptance_policy_gradients.sh [SEED ...]      (default seeds: 0 1 2)
#   ROWS  which rows (default: "a2c-cartpole a2c-pendulum reinforce-value reinforce-none qac")
#   OUT   where the run directories go (default: out/acceptance-pg; earlier runs of the same
#         row and seed there are removed)
#   TRAIN_FLAGS  extra flags for `regulus train` (e.g. "--steps 2000" to try the script out)
#   CARGO_TARGET_DIR is honoured.
# Cost per seed on one core of this machine class: a2c ~5 s (CartPole) and ~10 s (Pendulum),
# reinforce ~6 s without and ~15 s with the baseline, qac ~20 s.
set -euo pipefail
cd "$(dirname "$0")/.."
source tools/lib/acceptance.sh
SEEDS=("$@")
[ ${#SEEDS[@]} -gt 0 ] || SEEDS=(0 1 2)
ROWS=${ROWS:-"a2c-cartpole a2c-pendulum reinforce-value reinforce-none qac"}
OUT=${OUT:-out/acceptance-pg}

build_regulus
print_machine
status=0
for row in $ROWS; do
    extra=()
    case $row in
        a2c-cartpole) env=CartPole-v1 agent=a2c target=500 ;;
        a2c-pendulum) env=Pendulum-v1 agent=a2c target=-250 ;;
        reinforce-value) env=CartPole-v1 agent=reinforce target=475 ;;
        reinforce-none) env=CartPole-v1 agent=reinforce target=none
            extra=(--set 'reinforce.baseline="none"') ;;
        qac) env=CartPole-v1 agent=qac target=195 ;;
        *) echo "unknown row $row" >&2; exit 2 ;;
    esac
    printf '\n%s: %s on %s (preset configs/%s.%s.toml) %s\n' "$row" "$agent" "$env" "$env" "$agent" "${extra[*]:-}"
    printf '%6s %14s %10s\n' seed mean_return seconds
    returns=()
    for seed in "${SEEDS[@]}"; do
        dir="$OUT/$row-seed$seed"
        TRAIN_FLAGS="${TRAIN_FLAGS:-} ${extra[*]:-}" train_and_eval "$dir" "$env" "$agent" "$seed"
        mean=$(json_field "$dir.eval.json" mean_return)
        returns+=("$mean")
        printf '%6s %14.2f %10s\n' "$seed" "$mean" "$(cat "$dir.seconds")"
    done
    med=$(median "${returns[@]}")
    if [ "$target" = none ]; then
        printf '%6s %14.2f   (recorded)\n' median "$med"
    elif at_least "$med" "$target"; then
        printf '%6s %14.2f   meets the target %s\n' median "$med" "$target"
    else
        printf '%6s %14.2f   MISSES the target %s\n' median "$med" "$target"
        status=1
    fi
done
exit $status
