#!/usr/bin/env bash
# regulus against the Python anchors a user would pick instead, side by side on this machine:
# Stable-Baselines3 (torch) and SBX (JAX), each on one thread, on rl-baselines3-zoo's presets
# of TD3 (Pendulum-v1, [400, 300], 20k steps), SAC (Pendulum-v1, [256, 256], 20k steps) and
# DQN (CartPole-v1, [256, 256], 50k steps). Per round and algorithm the three run one after
# another, in an order that rotates from round to round, each pinned to the same core.
#
# Usage: tools/bench_anchors.sh [ROUNDS] [ALGO ...]   (default: 2 rounds of td3 sac dqn; ~10 min
#   a round on a Zen 5 core)
#   VENV       a venv with stable-baselines3 (tools/lib/sb3_venv.sh finds or makes one)
#   SBX_VENV   a venv with sbx-rl and jax (default .venv-sbx; made with
#              `pip install sbx-rl jax gymnasium` when it has none: ~3 GB with torch)
# regulus: `regulus train` with the preset and `--set loop.eval_every=0 --set
# loop.checkpoint_every=0` (the Python side evaluates nothing while training); its seconds
# are the summary's, which include its CSV logs and final checkpoint. Python: model.learn alone.
# Each side's return is the mean of 10 deterministic episodes after training.
set -euo pipefail
cd "$(dirname "$0")/.."
. tools/lib/acceptance.sh
. tools/lib/sb3_venv.sh
rounds=${1:-2}
shift || true
algos=("$@")
[ ${#algos[@]} -gt 0 ] || algos=(td3 sac dqn)
find_sb3_venv
SBX_VENV=${SBX_VENV:-.venv-sbx}
if ! "$SBX_VENV/bin/python" -c 'import sbx, jax' 2>/dev/null; then
    echo "installing sbx-rl and jax into $SBX_VENV ..." >&2
    "${PYTHON:-python3}" -m venv "$SBX_VENV"
    "$SBX_VENV/bin/pip" install -q sbx-rl jax gymnasium
fi
build_regulus
print_machine
lscpu | grep -E '^(CPU family|Model):' | tr -s ' ' | paste -sd' ' >&2
# Every side on one core: XLA keeps helper threads busy even with its thread flags (SBX ran at
# 1.8 CPU-seconds per second unpinned), so "one thread" is enforced by the scheduler.
pin="taskset -c $(( $(nproc) - 1 ))"
out=target/bench-anchors
mkdir -p "$out"
results=()
for round in $(seq 0 $((rounds - 1))); do
    for algo in "${algos[@]}"; do
        case $algo in
            td3) env=Pendulum-v1 ;;
            sac) env=Pendulum-v1 ;;
            dqn) env=CartPole-v1 ;;
            *) echo "error: unknown algorithm $algo (td3, sac or dqn)" >&2; exit 1 ;;
        esac
        sides=(regulus sb3 sbx)
        for k in $(seq 0 $((round % 3 - 1))); do sides=("${sides[@]:1}" "${sides[0]}"); done
        for side in "${sides[@]}"; do
            case $side in
                regulus)
                    run="$out/$algo-r$round"
                    rm -rf "$run"
                    $pin "$bin" train --env "$env" --agent "$algo" --seed "$round" --out "$run" --quiet --json \
                        --set loop.eval_every=0 --set loop.checkpoint_every=0 --set loop.tensorboard=false \
                        >"$run.json" 2>/dev/null
                    "$bin" eval --run "$run" --episodes 10 --json >"$run.eval.json"
                    line=$(python3 -c 'import json,sys; d, e = (json.load(open(f)) for f in sys.argv[1:3])
print(json.dumps({"lib": "regulus", "algo": sys.argv[3], "seconds": d["seconds"], "mean_return": e["mean_return"]}))' \
                        "$run.json" "$run.eval.json" "$algo")
                    ;;
                sb3) line=$($pin "$VENV/bin/python" tools/bench_anchor.py --lib sb3 --algo "$algo" --seed "$round") ;;
                sbx) line=$($pin "$SBX_VENV/bin/python" tools/bench_anchor.py --lib sbx --algo "$algo" --seed "$round") ;;
            esac
            echo "round $round: $line" >&2
            results+=("$line")
        done
    done
done
python3 - "${results[@]}" <<'PY'
import json, statistics, sys
rows = [json.loads(r) for r in sys.argv[1:]]
print("| algorithm | regulus s | SB3 s | SBX s | SB3 / regulus | SBX / regulus | returns (regulus, SB3, SBX) |")
print("|---|---:|---:|---:|---:|---:|---|")
for algo in dict.fromkeys(r["algo"] for r in rows):
    side = lambda lib: [r for r in rows if r["algo"] == algo and r["lib"] == lib]
    med = lambda lib: statistics.median(r["seconds"] for r in side(lib))
    ret = lambda lib: "/".join(f"{r['mean_return']:.0f}" for r in side(lib))
    print(f"| {algo} | {med('regulus'):.2f} | {med('sb3'):.1f} | {med('sbx'):.1f} | "
          f"{med('sb3') / med('regulus'):.1f}× | {med('sbx') / med('regulus'):.1f}× | {ret('regulus')}; {ret('sb3')}; {ret('sbx')} |")
PY
