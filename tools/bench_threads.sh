#!/usr/bin/env bash
# Two threads against one, regulus (`loop.threads`) next to Stable-Baselines3 (torch's
# intra-op threads), alternating in one run: TD3 Pendulum-v1 with the zoo's [400, 300]
# networks and SAC [256, 256] (regulus's `bench --quick` workloads: 2,000 steps, 1,000 random
# warm-up steps, then one update per collected step, batch 256), and SB3's TD3 [400, 300] on
# the same 2,000 steps with 1,000 warm-up steps (tools/bench_td3_sb3.py), so each side does
# the same 1,000 updates. Prints one line per run and a table of the medians and speed-ups.
#
# Usage: tools/bench_threads.sh [ROUNDS]      (default 3; a round is 1 and 2 threads of each)
#   VENV     the venv with stable-baselines3 (as tools/bench_td3_sb3.sh finds or makes it)
#   SB3=0    regulus alone
#   CARGO_TARGET_DIR is honoured.
#
# Cost on a 2-core machine: about 90 s a round with SB3. Give it both cores: anything else
# running takes them from the two-thread side first.
set -euo pipefail
cd "$(dirname "$0")/.."
ROUNDS=${1:-3}
SB3=${SB3:-1}

. tools/lib/sb3_venv.sh
[ "$SB3" != 1 ] || find_sb3_venv

lscpu | grep -E 'Model name|CPU family|^Model:' | sed 's/  */ /g' >&2
echo "flags: $(grep -o -w -E 'avx2|fma|avx512f' /proc/cpuinfo | sort -u | tr '\n' ' ')$(nproc) cores, load $(cut -d' ' -f1-3 /proc/loadavg)" >&2
cargo build --release -q -p regulus-cli
target=$(cargo metadata --format-version 1 --no-deps | python3 -c 'import json,sys; print(json.load(sys.stdin)["target_directory"])')
bin="$target/release/regulus"

results=$(mktemp)
trap 'rm -f "$results"' EXIT
for round in $(seq "$ROUNDS"); do
    for threads in 1 2; do
        "$bin" bench --quick --threads "$threads" --json td3-400-300 sac-256 2>/dev/null | python3 -c '
import json, sys
d = json.load(sys.stdin)
for w in d["workloads"]:
    print(json.dumps({"round": '"$round"', "side": "regulus " + w["name"], "threads": w["threads"], "seconds": w["training"]["seconds"],
                      "cpu_seconds": w["cpu_seconds"], "peak": d["peak"]["gflops"]}))' | tee -a "$results"
        if [ "$SB3" = 1 ]; then
            "$VENV/bin/python" tools/bench_td3_sb3.py --steps 2000 --learning-starts 1000 --net 400,300 \
                --episodes 1 --threads "$threads" | python3 -c '
import json, sys
r = json.loads(sys.stdin.readline())
print(json.dumps({"round": '"$round"', "side": "sb3 td3-400-300", "threads": r["threads"], "seconds": r["seconds"], "cpu_seconds": r["cpu_seconds"]}))' | tee -a "$results"
        fi
    done
done
python3 - "$results" <<'PY'
import json, statistics, sys
runs = [json.loads(line) for line in open(sys.argv[1])]
sides = sorted({r["side"] for r in runs})
print("| side | 1 thread s (median) | 2 threads s (median) | speed-up (median of rounds) | rounds' speed-ups |")
print("|---|---|---|---|---|")
for side in sides:
    by = {(r["round"], r["threads"]): r["seconds"] for r in runs if r["side"] == side}
    rounds = sorted({k[0] for k in by if (k[0], 1) in by and (k[0], 2) in by})
    one = [by[(k, 1)] for k in rounds]
    two = [by[(k, 2)] for k in rounds]
    ups = [a / b for a, b in zip(one, two)]
    print(f"| {side} | {statistics.median(one):.2f} | {statistics.median(two):.2f} | "
          f"{statistics.median(ups):.2f}× | {', '.join(f'{u:.2f}' for u in ups)} |")
PY
