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
set -euo pipefail
cd "$(dirname "$0")/.."
SEEDS=("$@")
[ ${#SEEDS[@]} -gt 0 ] || SEEDS=(0 1 2)
AGENTS=${AGENTS:-"td3 ddpg ddpg-per dqn"}
OUT=${OUT:-out/acceptance-robot}
JOBS=${JOBS:-2}

cargo build --release -q -p regulus-cli
target=$(cargo metadata --format-version 1 --no-deps \
    | python3 -c 'import json,sys; print(json.load(sys.stdin)["target_directory"])')
bin="$target/release/regulus"
echo "machine: $(lscpu | grep 'Model name' | sed 's/Model name: *//'), $(nproc) cores, load $(cut -d' ' -f1-3 /proc/loadavg)" >&2
rm -rf "$OUT"
mkdir -p "$OUT"

one() {
    local agent=$1 seed=$2 env=robot-nav
    [ "$agent" = dqn ] && env=robot-nav-discrete
    local dir="$OUT/$env.$agent.s$seed"
    local start=$SECONDS
    "$bin" train --env "$env" --agent "$agent" --seed "$seed" --quiet --out "$dir" >"$dir.log" 2>&1
    echo $((SECONDS - start)) >"$dir.seconds"
    "$bin" eval --run "$dir" --episodes 100 --seed 1000000 --json >"$dir.eval.json"
}
export -f one
export bin OUT
for agent in $AGENTS; do
    for seed in "${SEEDS[@]}"; do echo "$agent $seed"; done
done | xargs -P "$JOBS" -L 1 bash -c 'one $0 $1'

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
