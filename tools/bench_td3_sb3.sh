#!/usr/bin/env bash
# Wall-clock of 20,000 steps of TD3 on Pendulum-v1, regulus next to Stable-Baselines3, on the
# same machine in the same run, with rl-baselines3-zoo's hyperparameters (regulus's preset
# configs/Pendulum-v1.td3.toml, SB3's in tools/bench_td3_sb3.py: 10,000 random warm-up steps,
# then 200 updates after each 200-step episode, batch 256, γ 0.98), for the zoo's [400, 300]
# networks and for [64, 64]; the final return of each (10 deterministic episodes); a table
# with the ratio of times and its median per network size.
#
# Usage: tools/bench_td3_sb3.sh [SEED ...]      (default seeds: 0 1 2)
#   NETS     network sizes to run (default: "400,300 64,64")
#   VENV     the venv with stable-baselines3. Default: .venv-bench under the repo if it has
#            SB3, else the first ~/.cache/regulus-ci/venv-*/ that has it (CI's), else
#            .venv-bench is created with `pip install stable-baselines3 gymnasium` (PyPI's
#            Linux torch is a CUDA build: ~2.5 GB of wheels, ~5.5 GB on disk; CPU only here).
#   PYTHON   the Python that creates the venv (default: python3)
#   CARGO_TARGET_DIR is honoured.
#
# Per seed and size the two sides run back to back, their order alternating, so drifting
# machine load hits both alike. Both run on one thread. Timed: training alone. regulus: the
# seconds of `regulus train`'s summary line with `--set loop.eval_every=0` (SB3 evaluates
# nothing during training here) and `--set loop.checkpoint_every=0` (the final checkpoint and
# the CSV logs are still inside the timed seconds; SB3 writes nothing), then `regulus eval
# --episodes 10`. SB3: `model.learn(20000)` timed with time.perf_counter, then
# `evaluate_policy` over 10 deterministic episodes. CPU seconds (user + system) of each side
# are reported too. Cost on a 2-core machine: [400, 300] a few minutes per side and seed,
# [64, 64] well under one.
set -euo pipefail
cd "$(dirname "$0")/.."
PYTHON=${PYTHON:-python3}
NETS=${NETS:-"400,300 64,64"}
SEEDS=("$@")
[ ${#SEEDS[@]} -gt 0 ] || SEEDS=(0 1 2)

. tools/lib/sb3_venv.sh
find_sb3_venv

echo "machine: $(lscpu | grep 'Model name' | sed 's/Model name: *//'), $(nproc) cores, load $(cut -d' ' -f1-3 /proc/loadavg)" >&2
cargo build --release -q -p regulus-cli
target=$(cargo metadata --format-version 1 --no-deps \
    | "$VENV/bin/python" -c 'import json,sys; print(json.load(sys.stdin)["target_directory"])')
bin="$target/release/regulus"
echo "$(rustc --version)" >&2

work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
results="$work/results"

run_regulus() {
    local seed=$1 net=$2 out="$work/regulus-$1-${2/,/x}" summary secs cpu
    { TIMEFORMAT='%U %S'; time "$bin" train --env Pendulum-v1 --agent td3 --out "$out" \
        --seed "$seed" --quiet --set loop.eval_every=0 --set loop.checkpoint_every=0 \
        --set "td3.hidden=[$net]" >"$work/train.log" 2>&1; } 2>"$work/cpu"
    summary=$(grep ' steps, .* in ' "$work/train.log")
    cpu=$(awk '{print $1 + $2}' "$work/cpu")
    echo "  regulus [$net]: $summary; cpu $cpu s" >&2
    secs=$(sed -E 's/.* in ([0-9.]+) s.*/\1/' <<<"$summary")
    echo "regulus $seed $net $secs $cpu $("$bin" eval --run "$out" --episodes 10 --json)" >>"$results"
}

run_sb3() {
    local seed=$1 net=$2 line
    line=$("$VENV/bin/python" tools/bench_td3_sb3.py --seed "$seed" --steps 20000 --net "$net" --episodes 10)
    echo "  sb3 [$net]: $line" >&2
    echo "sb3 $seed $net - - $line" >>"$results"
}

i=0
for net in $NETS; do
    for seed in "${SEEDS[@]}"; do
        echo "[$net] seed $seed ..." >&2
        if [ $((i % 2)) -eq 0 ]; then run_regulus "$seed" "$net"; run_sb3 "$seed" "$net"
        else run_sb3 "$seed" "$net"; run_regulus "$seed" "$net"; fi
        i=$((i + 1))
    done
done

RESULTS="$results" "$VENV/bin/python" - <<'PY'
import json, os, statistics
rows, versions = {}, None
with open(os.environ["RESULTS"]) as f:
    for line in f:
        side, seed, net, secs, cpu, text = line.split(" ", 5)
        r = json.loads(text)
        row = rows.setdefault((net, int(seed)), {})
        if side == "regulus":
            row["rs"], row["rc"], row["rr"] = float(secs), float(cpu), r
        else:
            row["ss"], row["sc"], row["sr"] = r["seconds"], r["cpu_seconds"], r
            versions = r
print(f"\nstable-baselines3 {versions['stable_baselines3']}, torch {versions['torch']} (CPU, "
      f"{versions['threads']} thread), gymnasium {versions['gymnasium']}, numpy "
      f"{versions['numpy']}, Python {versions['python']}")
print("| net | seed | regulus s (CPU s) | regulus final return | SB3 s (CPU s) | SB3 final return "
      "| ratio | CPU ratio |")
print("|---|---:|---:|---:|---:|---:|---:|---:|")
by_net = {}
for (net, seed), r in sorted(rows.items(), key=lambda kv: (kv[0][0] != "400,300", kv[0])):
    ratio, cpu_ratio = r["ss"] / r["rs"], r["sc"] / r["rc"]
    by_net.setdefault(net, []).append((ratio, cpu_ratio))
    print(f"| [{net}] | {seed} | {r['rs']:.1f} ({r['rc']:.1f}) "
          f"| {r['rr']['mean_return']:.1f} ± {r['rr']['std_return']:.1f} "
          f"| {r['ss']:.1f} ({r['sc']:.1f}) "
          f"| {r['sr']['mean_return']:.1f} ± {r['sr']['std_return']:.1f} "
          f"| {ratio:.1f}x | {cpu_ratio:.1f}x |")
for net, rs in by_net.items():
    print(f"[{net}] median ratio (SB3 / regulus): {statistics.median(r[0] for r in rs):.1f}x wall-clock, "
          f"{statistics.median(r[1] for r in rs):.1f}x CPU")
print("final return: mean ± std over 10 deterministic episodes after 20,000 training steps")
PY
