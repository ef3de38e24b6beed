#!/usr/bin/env bash
# The slides' simple actor-critic (Algorithm 3) with tables on the slides' gridworld, against
# value iteration's optimal policy, next to tabular Q-learning and SARSA at about the same
# number of env steps. Per learner and seed: `regulus solve --method M --seed S --json`,
# then how many of the 12 cells with a choice differ from `regulus solve --method vi`.
# Prints a markdown table: cells wrong per seed, seeds with none wrong, and the env steps.
#
# Usage: tools/acceptance_qac_gridworld.sh [SEEDS]     (default 20: seeds 0 … 19)
#   QAC_STEPS   the actor-critic's env steps (default 20000, the issue's budget)
#   EPISODES    Q-learning's and SARSA's episodes (default 1000: about 20k steps for Q-learning)
set -euo pipefail
cd "$(dirname "$0")/.."
source tools/lib/acceptance.sh
SEEDS=${1:-20}
QAC_STEPS=${QAC_STEPS:-20000}
EPISODES=${EPISODES:-1000}
build_regulus
print_machine
optimal=$("$bin" solve --json)
row() {
    local method=$1 iterations=$2 wrong=() steps=()
    for seed in $(seq 0 $((SEEDS - 1))); do
        read -r w s < <("$bin" solve --method "$method" --iterations "$iterations" --seed "$seed" --json \
            | python3 -c '
import json, sys
star = json.loads(sys.argv[1])["policy"]
d = json.load(sys.stdin)
print(sum(a != b for ra, rb in zip(d["policy"], star) for a, b in zip(ra, rb)), d["steps"])' "$optimal")
        wrong+=("$w"); steps+=("$s")
    done
    local exact=0 total=0
    for w in "${wrong[@]}"; do [ "$w" = 0 ] && exact=$((exact + 1)); done
    for s in "${steps[@]}"; do total=$((total + s)); done
    echo "| $method | $iterations | $((total / SEEDS)) | ${wrong[*]} | $exact of $SEEDS |"
}
printf '| learner | steps or episodes | mean env steps | cells wrong, seeds 0 … %d | seeds with π = π* |\n|---|---|---|---|---|\n' $((SEEDS - 1))
row qac "$QAC_STEPS"
row q-learning "$EPISODES"
row sarsa "$EPISODES"
