#!/usr/bin/env bash
# Wall-clock of 50,000 steps of DQN on CartPole-v1, regulus next to Stable-Baselines3, on the
# same machine in the same run, with the same hyperparameters (rl-baselines3-zoo's; regulus's
# preset configs/CartPole-v1.dqn.toml, SB3's in tools/bench_dqn_sb3.py), and the final return
# of each (10 deterministic episodes); prints a table with the ratio of times and its median.
#
# Usage: tools/bench_dqn_sb3.sh [SEED ...]      (default seeds: 0 1 2)
#   VENV     the venv with stable-baselines3 (default: .venv-bench under the repo, git-ignored);
#            created with `pip install stable-baselines3 gymnasium` when it has no SB3. PyPI's
#            Linux torch wheel is a CUDA build: this pulls ~2.5 GB of wheels (torch and the
#            nvidia-* CUDA libraries it links against, needed even to import it on a CPU) and
#            takes ~5.5 GB on disk; the run itself uses the CPU only.
#   PYTHON   the Python that creates the venv (default: python3)
#   CARGO_TARGET_DIR is honoured.
#
# Per seed the two sides run back to back, their order alternating from seed to seed, so that
# drifting machine load hits both alike. Both run on one thread. Timed: training alone.
# regulus: the seconds of `regulus train`'s summary line, run with `--set loop.eval_every=0`
# (SB3 evaluates nothing during training here) and `--set loop.checkpoint_every=0` (no
# periodic checkpoint; the final one, with the replay buffer, is still written and is inside
# the timed seconds, as are the run's CSV logs; SB3 writes nothing), then
# `regulus eval --episodes 10`. SB3: `model.learn(50000)` timed with time.perf_counter, then
# `evaluate_policy` over 10 deterministic episodes. Each side's CPU time (user + system) is
# reported too: on a loaded machine it moves less than wall-clock. ~4-5 min per seed on a
# 2-core machine.
set -euo pipefail
cd "$(dirname "$0")/.."
PYTHON=${PYTHON:-python3}
VENV=${VENV:-.venv-bench}
SEEDS=("$@")
[ ${#SEEDS[@]} -gt 0 ] || SEEDS=(0 1 2)

if ! "$VENV/bin/python" -c 'import stable_baselines3, torch, gymnasium' 2>/dev/null; then
    echo "installing stable-baselines3 and gymnasium into $VENV (torch: ~2.5 GB download) ..." >&2
    "$PYTHON" -m venv "$VENV"
    "$VENV/bin/pip" install -q stable-baselines3 gymnasium
fi

echo "machine: $(lscpu | grep 'Model name' | sed 's/Model name: *//'), $(nproc) cores" >&2
cargo build --release -q -p regulus-cli
target=$(cargo metadata --format-version 1 --no-deps \
    | "$VENV/bin/python" -c 'import json,sys; print(json.load(sys.stdin)["target_directory"])')
bin="$target/release/regulus"
echo "$("$bin" --version 2>/dev/null || echo regulus), $(rustc --version)" >&2

work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
results="$work/results"

run_regulus() {
    local seed=$1 out="$work/regulus-$1" summary secs cpu
    # bash's `time` gives the process's CPU seconds (user + system: training, plus start-up,
    # reading the config and drawing training.png after the timed loop).
    { TIMEFORMAT='%U %S'; time "$bin" train --env CartPole-v1 --agent dqn --out "$out" \
        --seed "$seed" --quiet --set loop.eval_every=0 --set loop.checkpoint_every=0 \
        >"$work/train.log" 2>&1; } 2>"$work/cpu"
    summary=$(grep ' steps, .* in ' "$work/train.log")
    cpu=$(awk '{print $1 + $2}' "$work/cpu")
    echo "  regulus: $summary; cpu $cpu s" >&2
    secs=$(sed -E 's/.* in ([0-9.]+) s.*/\1/' <<<"$summary")
    echo "regulus $seed $secs $cpu $("$bin" eval --run "$out" --episodes 10 --json)" >>"$results"
}

run_sb3() {
    local seed=$1 line
    line=$("$VENV/bin/python" tools/bench_dqn_sb3.py --seed "$seed" --steps 50000 --episodes 10)
    echo "  sb3: $line" >&2
    echo "sb3 $seed - - $line" >>"$results"
}

i=0
for seed in "${SEEDS[@]}"; do
    echo "seed $seed ..." >&2
    if [ $((i % 2)) -eq 0 ]; then run_regulus "$seed"; run_sb3 "$seed"
    else run_sb3 "$seed"; run_regulus "$seed"; fi
    i=$((i + 1))
done

RESULTS="$results" "$VENV/bin/python" - <<'PY'
import json, os, statistics
rows, versions = {}, None
with open(os.environ["RESULTS"]) as f:
    for line in f:
        side, seed, secs, cpu, text = line.split(" ", 4)
        r = json.loads(text)
        row = rows.setdefault(int(seed), {})
        if side == "regulus":
            row["rs"], row["rc"], row["rr"] = float(secs), float(cpu), r
        else:
            row["ss"], row["sc"], row["sr"] = r["seconds"], r["cpu_seconds"], r
            versions = r
print(f"\nstable-baselines3 {versions['stable_baselines3']}, torch {versions['torch']} (CPU, "
      f"{versions['threads']} thread), gymnasium {versions['gymnasium']}, numpy "
      f"{versions['numpy']}, Python {versions['python']}")
print("| seed | regulus s (CPU s) | regulus final return | SB3 s (CPU s) | SB3 final return "
      "| ratio | CPU ratio |")
print("|---:|---:|---:|---:|---:|---:|---:|")
ratios, cpu_ratios = [], []
for seed, r in sorted(rows.items()):
    ratio, cpu_ratio = r["ss"] / r["rs"], r["sc"] / r["rc"]
    ratios.append(ratio)
    cpu_ratios.append(cpu_ratio)
    print(f"| {seed} | {r['rs']:.1f} ({r['rc']:.1f}) "
          f"| {r['rr']['mean_return']:.1f} ± {r['rr']['std_return']:.1f} "
          f"| {r['ss']:.1f} ({r['sc']:.1f}) "
          f"| {r['sr']['mean_return']:.1f} ± {r['sr']['std_return']:.1f} "
          f"| {ratio:.1f}x | {cpu_ratio:.1f}x |")
print(f"median ratio (SB3 seconds / regulus seconds): {statistics.median(ratios):.1f}x wall-clock, "
      f"{statistics.median(cpu_ratios):.1f}x CPU")
print("final return: mean ± std over 10 deterministic episodes after 50,000 training steps")
PY
