#!/usr/bin/env bash
# dlqe for n = 4 and n = 8: regulus (criterion, crates/regulus/benches/kalman.rs) next to
# python-control (tools/bench_kalman_control.py), same matrices (tests/fixtures/kalman), same
# run; prints both times and the ratio.
#
# Usage: tools/bench_kalman.sh
#   PYTHON   a Python with numpy and python-control (default: python3)
#   CARGO_TARGET_DIR is honoured (criterion's results are read from <target>/criterion).
set -euo pipefail
cd "$(dirname "$0")/.."
PYTHON=${PYTHON:-python3}

echo "machine: $(lscpu | grep 'Model name' | sed 's/Model name: *//'), load $(cut -d' ' -f1-3 /proc/loadavg)"
cargo bench -p regulus --bench kalman -- --noplot
target=$(cargo metadata --format-version 1 --no-deps | "$PYTHON" -c 'import json,sys; print(json.load(sys.stdin)["target_directory"])')
control_json=$("$PYTHON" tools/bench_kalman_control.py --json)

TARGET="$target" CONTROL_JSON="$control_json" "$PYTHON" - <<'PY'
import json, os
target = os.environ["TARGET"]
ref = json.loads(os.environ["CONTROL_JSON"])
print(f"\npython-control {ref['control']}, numpy {ref['numpy']}")
print(f"{'problem':<18} {'regulus best':>13} {'median':>9} {'control best':>13} {'median':>9} {'ratio best':>11} {'median':>7}")
for name in ("dlqe_cartpole_n4", "dlqe_random_n8"):
    base = os.path.join(target, "criterion", "kalman", name, "new")
    with open(os.path.join(base, "estimates.json")) as f:
        median = json.load(f)["median"]["point_estimate"] / 1e3
    with open(os.path.join(base, "sample.json")) as f:
        s = json.load(f)
    best = min(t / i for t, i in zip(s["times"], s["iters"])) / 1e3
    py = ref[name]
    print(f"{name:<18} {best:>10.1f} us {median:>6.1f} us {py['best_us']:>10.1f} us {py['median_us']:>6.1f} us"
          f" {py['best_us'] / best:>10.1f}x {py['median_us'] / median:>6.1f}x")
print("ratio = python-control time / regulus time")
PY
