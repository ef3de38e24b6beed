#!/usr/bin/env bash
# Acceptance runs on the survey's mobile-robot navigation (stage map, random start and goal):
# TD3, DDPG and DDPG with rank-based prioritized replay on robot-nav, and DQN on
# robot-nav-discrete (5 turn rates), each with its preset configs/<env>.<agent>.toml
# (2×64 networks, batch 128, 100 000 env steps). Per agent and seed:
#   `regulus train --env ENV --agent A --seed S --out DIR`, then
#   `regulus eval --run DIR --episodes 100 --seed 1000000 --json` (100 deterministic episodes
#   from random start/goal pairs none of the training resets used).
# Prints a markdown table: success rate and mean return per seed, their mean, training time;
# the target is TD3 reaching the goal in ≥ 90 % of the 100 episodes.
#
# Usage: tools/acceptance_robot.sh [SEED ...]     (default seeds: 0 1 2)
#   AGENTS   which agents (default: "td3 ddpg ddpg-per dqn")
#   OUT      where the run directories go (default: out/acceptance-robot; earlier runs there
#            are removed)
#   JOBS     runs at once (default: 2)
#   TRAIN_FLAGS  extra flags for `regulus train` (e.g. "--steps 2000" to try the script out)
set -euo pipefail
cd "$(dirname "$0")/.."
source tools/lib/acceptance.sh
SEEDS=("$@")
[ ${#SEEDS[@]} -gt 0 ] || SEEDS=(0 1 2)
AGENTS=${AGENTS:-"td3 ddpg ddpg-per dqn"}
OUT=${OUT:-out/acceptance-robot}
JOBS=${JOBS:-2}
TRAIN_FLAGS=${TRAIN_FLAGS:-}

build_regulus
print_machine
rm -rf "$OUT"
mkdir -p "$OUT"

export -f train_and_eval
export bin OUT TRAIN_FLAGS
for agent in $AGENTS; do
    for seed in "${SEEDS[@]}"; do echo "$agent $seed"; done
done | xargs -P "$JOBS" -L 1 bash -c '
    env=robot-nav; [ "$0" = dqn ] && env=robot-nav-discrete
    train_and_eval "$OUT/$env.$0.s$1" "$env" "$0" "$1" --episodes 100 --seed 1000000'

printf '| agent | env | success rate per seed | mean success | mean return per seed | train s per seed |\n|---|---|---|---|---|---|\n'
for agent in $AGENTS; do
    env=robot-nav
    [ "$agent" = dqn ] && env=robot-nav-discrete
    python3 - "$OUT" "$env" "$agent" "${SEEDS[@]}" <<'PY'
import json, sys
out, env, agent, *seeds = sys.argv[1:]
rates, rets, secs = [], [], []
for s in seeds:
    base = f"{out}/{env}.{agent}.s{s}"
    d = json.load(open(base + ".eval.json"))
    rates.append(d["success_rate"]); rets.append(d["mean_return"])
    secs.append(open(base + ".seconds").read().strip())
fmt = lambda xs, f: ", ".join(f.format(x) for x in xs)
print(f"| {agent} | {env} | {fmt([100*r for r in rates], '{:.0f} %')} | {100*sum(rates)/len(rates):.0f} % "
      f"| {fmt(rets, '{:.1f}')} | {', '.join(secs)} |")
PY
done
