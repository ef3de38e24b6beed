#!/usr/bin/env bash
# Acceptance runs of TD3 on the thesis's swing-up and balance envs through the CLI, each with
# its preset configs/<env>.td3.toml (2×128 networks, batch 256). Per env and seed:
#   `regulus train --env ENV --agent td3 --seed S --out DIR`, then
#   swing-ups       `regulus simulate --policy DIR --seed k` for k = 0 … 9: ten deterministic
#                   episodes from the task's start (hanging, θ = π ± 0.05); a seed has learned
#                   the task when the pole is upright and held in all ten (not terminated and
#                   |θ| ≤ 0.2 rad over the last 10 % of the episode, study/swingup.rs's test);
#   furuta-balance  `regulus simulate --policy DIR --init 0,0,±θ₀,0` for θ₀ = 5°, 10°, …, 45°:
#                   the largest θ₀ up to which every start is held (same test), next to the
#                   discrete LQR's from the same starts; a seed balances when it holds at least
#                   every start the LQR holds. `regulus eval` (10 episodes, θ₀ ~ U(±45°)) adds
#                   how many of those ran their 300 steps without falling.
# The target is met when at least 2 of the 3 seeds pass (the median seed). Exit status 1 when
# one is missed. Prints a table per env.
#
# Usage: tools/acceptance_td3_thesis.sh [SEED ...]      (default seeds: 0 1 2)
#   ENVS   default "pendulum-swingup cartpole-swingup furuta-balance"; furuta-swingup
#          (Table 1 parameters, 200k steps) may be added
#   OUT    where the run directories go (default: out/acceptance-td3-thesis)
#   JOBS   trainings at once (default: 1)
#   TRAIN_FLAGS  extra flags for `regulus train` (e.g. "--steps 2000" to try the script out)
#   CARGO_TARGET_DIR is honoured.
# Cost per seed on one core of this machine class: pendulum-swingup (50k steps) ~4 min,
# cartpole-swingup (100k) ~8 min, furuta-balance (60k) ~6 min, furuta-swingup (200k) ~20 min.
set -euo pipefail
cd "$(dirname "$0")/.."
source tools/lib/acceptance.sh
SEEDS=("$@")
[ ${#SEEDS[@]} -gt 0 ] || SEEDS=(0 1 2)
ENVS=${ENVS:-"pendulum-swingup cartpole-swingup furuta-balance"}
OUT=${OUT:-out/acceptance-td3-thesis}
JOBS=${JOBS:-1}
TRAIN_FLAGS=${TRAIN_FLAGS:-}
need=$(( (2 * ${#SEEDS[@]} + 2) / 3 ))

build_regulus
print_machine
for env in $ENVS; do
    case $env in
        pendulum-swingup | cartpole-swingup | furuta-swingup | furuta-balance) ;;
        *) echo "unknown env $env" >&2; exit 2 ;;
    esac
done

# The trainings, JOBS at once; evaluation afterwards.
export -f train_and_eval
export bin OUT TRAIN_FLAGS
for env in $ENVS; do
    for seed in "${SEEDS[@]}"; do echo "$env $seed"; done
done | xargs -P "$JOBS" -L 1 bash -c 'train_and_eval "$OUT/$0-seed$1" "$0" td3 "$1"'

# Largest θ₀ (degrees, of 5, 10, …, 45) up to which POLICY holds every start ±θ₀.
held_up_to() {
    local policy=$1 tag=$2 largest=0 deg sign csv verdict worst
    shift 2
    for deg in 5 10 15 20 25 30 35 40 45; do
        for sign in "" -; do
            csv="$OUT/furuta-balance-$tag.start$sign$deg.csv"
            "$bin" simulate --env furuta-balance --policy "$policy" "$@" \
                --init "0,0,$sign$(python3 -c "import math; print(math.radians($deg))"),0" --out "$csv" >/dev/null 2>&1
            read -r verdict worst <<<"$(held_upright "$csv" theta balance)"
            [ "$verdict" = held ] || { echo "$largest"; return; }
        done
        largest=$deg
    done
    echo "$largest"
}

status=0
for env in $ENVS; do
    passed=0
    printf '\nTD3 on %s (preset configs/%s.td3.toml)\n' "$env" "$env"
    if [ "$env" = furuta-balance ]; then
        lqr=$(held_up_to lqr lqr --discrete)
        printf '%6s %22s %26s %10s\n' seed 'held up to θ₀ (LQR)' 'eval: not fallen of 10' seconds
        for seed in "${SEEDS[@]}"; do
            dir="$OUT/$env-seed$seed"
            up_to=$(held_up_to "$dir" "seed$seed")
            standing=$(python3 -c 'import json,sys; print(sum(l == 300 for l in json.load(open(sys.argv[1]))["lengths"]))' "$dir.eval.json")
            [ "$up_to" -ge "$lqr" ] && passed=$((passed + 1))
            printf '%6s %22s %26s %10s\n' "$seed" "$up_to° ($lqr°)" "$standing" "$(cat "$dir.seconds")"
        done
    else
        printf '%6s %18s %20s %14s %10s\n' seed 'held (of 10)' 'worst final |θ|' 'eval return' seconds
        for seed in "${SEEDS[@]}"; do
            dir="$OUT/$env-seed$seed" held=0 worst_all=0
            for k in 0 1 2 3 4 5 6 7 8 9; do
                csv="$dir.episode$k.csv"
                "$bin" simulate --env "$env" --policy "$dir" --seed "$k" --out "$csv" >/dev/null 2>&1
                read -r verdict worst <<<"$(held_upright "$csv" theta)"
                [ "$verdict" = held ] && held=$((held + 1))
                worst_all=$(python3 -c "print(max($worst_all, $worst))")
            done
            [ $held = 10 ] && passed=$((passed + 1))
            printf '%6s %18s %20s %14.1f %10s\n' "$seed" "$held" "$worst_all" \
                "$(json_field "$dir.eval.json" mean_return)" "$(cat "$dir.seconds")"
        done
    fi
    if [ $passed -ge $need ]; then verdict=meets; else verdict=MISSES; status=1; fi
    printf '%d of %d seeds pass: %s the target (%d of %d)\n' "$passed" "${#SEEDS[@]}" "$verdict" "$need" "${#SEEDS[@]}"
done
exit $status
