#!/usr/bin/env bash
# Acceptance runs of DQN through the CLI, with the presets:
#   CartPole-v1       configs/CartPole-v1.dqn.toml (rl-baselines3-zoo: 50 000 steps, [256, 256]);
#                     `regulus eval --json` over 10 deterministic episodes; target: mean ≥ 475
#                     for at least 2 of the seeds' 3.
#   pendulum-balance  configs/pendulum-balance.dqn.toml (the thesis's 2×128, 21 torque levels);
#                     `regulus simulate --init ±30°,0` — one deterministic episode (100 steps) from
#                     each of θ₀ = +30° and −30°; balanced when the pole never passes 90° and
#                     |θ| ≤ 0.2 rad over the last 10 % of it (the study's "held upright",
#                     study/swingup.rs); target: both starts
#                     balanced for at least 2 of the seeds' 3. The LQR's episode from the same
#                     starts is printed next to it.
# Exit status 1 when a target is missed.
#
# Usage: tools/acceptance_dqn.sh [SEED ...]      (default seeds: 0 1 2)
#   ENVS   which of the two (default: "CartPole-v1 pendulum-balance")
#   OUT    where the run directories go (default: out/acceptance-dqn)
#   TRAIN_FLAGS  extra flags for `regulus train` (e.g. "--steps 2000" to try the script out)
#   CARGO_TARGET_DIR is honoured.
# Cost per seed on one core of this machine class: CartPole-v1 ~30 s, pendulum-balance ~1 min.
set -euo pipefail
cd "$(dirname "$0")/.."
source tools/lib/acceptance.sh
SEEDS=("$@")
[ ${#SEEDS[@]} -gt 0 ] || SEEDS=(0 1 2)
ENVS=${ENVS:-"CartPole-v1 pendulum-balance"}
OUT=${OUT:-out/acceptance-dqn}
THIRTY_DEG=0.5235987755982988
need=$(( (2 * ${#SEEDS[@]} + 2) / 3 ))

build_regulus
print_machine
status=0
for env in $ENVS; do
    passed=0
    case $env in
        CartPole-v1)
            printf '\nDQN on CartPole-v1 (preset configs/CartPole-v1.dqn.toml), target mean ≥ 475\n'
            printf '%6s %14s %10s\n' seed mean_return seconds
            for seed in "${SEEDS[@]}"; do
                dir="$OUT/$env-seed$seed"
                train_and_eval "$dir" "$env" dqn "$seed"
                mean=$(json_field "$dir.eval.json" mean_return)
                at_least "$mean" 475 && passed=$((passed + 1))
                printf '%6s %14.2f %10s\n' "$seed" "$mean" "$(cat "$dir.seconds")"
            done
            ;;
        pendulum-balance)
            printf '\nDQN on pendulum-balance (preset configs/pendulum-balance.dqn.toml) from θ₀ = ±30°\n'
            printf '%6s %22s %22s %10s\n' seed '+30°: |θ| end, return' '−30°: |θ| end, return' seconds
            for seed in "${SEEDS[@]}" lqr; do
                row=() ok=1 policy=lqr
                if [ "$seed" != lqr ]; then
                    dir="$OUT/$env-seed$seed"
                    train_and_eval "$dir" "$env" dqn "$seed"
                    policy=$dir
                fi
                for sign in "" -; do
                    csv="$OUT/$env-$seed.start$sign.csv"
                    "$bin" simulate --env "$env" --policy "$policy" --init "$sign$THIRTY_DEG,0" --out "$csv" >/dev/null 2>&1
                    read -r verdict worst <<<"$(held_upright "$csv" theta balance)"
                    ret=$(python3 -c 'import csv,sys; print(round(sum(float(r["reward"]) for r in csv.DictReader(open(sys.argv[1]))), 1))' "$csv")
                    [ "$verdict" = held ] || ok=0
                    row+=("$verdict $worst, $ret")
                done
                [ "$seed" != lqr ] && [ $ok = 1 ] && passed=$((passed + 1))
                secs=-
                [ "$seed" != lqr ] && secs=$(cat "$OUT/$env-seed$seed.seconds")
                printf '%6s %22s %22s %10s\n' "$seed" "${row[0]}" "${row[1]}" "$secs"
            done
            ;;
        *) echo "unknown env $env (CartPole-v1 or pendulum-balance)" >&2; exit 2 ;;
    esac
    if [ $passed -ge $need ]; then verdict=meets; else verdict=MISSES; status=1; fi
    printf '%d of %d seeds pass: %s the target (%d of %d)\n' "$passed" "${#SEEDS[@]}" "$verdict" "$need" "${#SEEDS[@]}"
done
exit $status
