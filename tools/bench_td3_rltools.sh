#!/usr/bin/env bash
# TD3 on Pendulum-v1 in RLtools' configuration, against its published bar: 10 000 steps in
# 1.7 s without evaluation, 20 000 steps in 3.7 s with an evaluation of 10 episodes every
# 1 000 steps, final return −138 (seed 0; −140 to −170 on other seeds).
#
# Configuration (crates/regulus/benches/td3_rltools.rs): 2×64 ReLU hidden layers, batch 100,
# actor and target updates every 2 critic updates, 100 random warm-up steps, Adam lr 1e-3,
# replay capacity 10 000, γ 0.99, τ 0.005, target smoothing N(0, 0.2²) clipped at 0.5,
# exploration N(0, 0.1²), one update per env step, one thread. The library's training loop runs
# in-process without a run directory (no CSV logs, no checkpoint), as RLtools times it.
#
# Per seed it prints, for both runs, the wall-clock and CPU seconds of the training call, the
# heap allocations it made, and the returns: for the 10k run a final evaluation of 10
# deterministic episodes (untimed); for the 20k run the loop's last evaluation (at step
# 20 000, inside the timing) and the same final evaluation.
#
# Usage: tools/bench_td3_rltools.sh [SEED ...]      (default seeds: 0 1 2; ~1 min)
#   CARGO_TARGET_DIR is honoured.
set -euo pipefail
cd "$(dirname "$0")/.."
SEEDS=("$@")
[ ${#SEEDS[@]} -gt 0 ] || SEEDS=(0 1 2)

bin=$(cargo bench -q -p regulus --bench td3_rltools --no-run --message-format=json \
    | python3 -c 'import json,sys
for line in sys.stdin:
    m = json.loads(line)
    if m.get("reason") == "compiler-artifact" and m["target"]["name"] == "td3_rltools" and m.get("executable"):
        print(m["executable"])')
[ -x "$bin" ] || { echo "could not find the td3_rltools bench binary" >&2; exit 1; }

echo "machine: $(lscpu | grep 'Model name' | sed 's/Model name: *//'), $(nproc) cores, load $(cut -d' ' -f1-3 /proc/loadavg)"
echo "RLtools bar: 10k steps 1.7 s (no eval); 20k steps 3.7 s (eval 10 episodes every 1k); final return -138 (seed 0)"
printf '\n%4s | %8s %8s %7s %10s | %8s %8s %7s %10s %10s\n' seed "10k wall" "10k cpu" allocs final "20k wall" "20k cpu" allocs "last eval" final
results=()
for seed in "${SEEDS[@]}"; do
    short=$("$bin" --seed "$seed" --steps 10000)
    long=$("$bin" --seed "$seed" --steps 20000 --eval-every 1000 --eval-episodes 10)
    results+=("$short" "$long")
    python3 - "$seed" "$short" "$long" <<'EOF'
import json, sys
seed, a, b = sys.argv[1], json.loads(sys.argv[2]), json.loads(sys.argv[3])
print(f"{seed:>4} | {a['wall_s']:8.2f} {a['cpu_s']:8.2f} {a['allocations']:7d} {a['final_return']:10.1f} | "
      f"{b['wall_s']:8.2f} {b['cpu_s']:8.2f} {b['allocations']:7d} {b['last_eval']:10.1f} {b['final_return']:10.1f}")
for r in (a, b):
    if r.get("q_overestimate"):
        print(f"     warning: mean Q above the bound: {r['q_overestimate']}")
EOF
done
python3 - "${results[@]}" <<'EOF'
import json, statistics, sys
runs = [json.loads(r) for r in sys.argv[1:]]
short, long = runs[0::2], runs[1::2]
med = lambda rs, k: statistics.median(r[k] for r in rs)
print(f"\nmedian: 10k {med(short, 'wall_s'):.2f} s wall, {med(short, 'cpu_s'):.2f} s CPU (bar 1.7 s); "
      f"20k+eval {med(long, 'wall_s'):.2f} s wall, {med(long, 'cpu_s'):.2f} s CPU (bar 3.7 s); "
      f"last eval at 20k {med(long, 'last_eval'):.1f} (bar -138 on seed 0, -140 to -170 others)")
EOF
