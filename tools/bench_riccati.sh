#!/usr/bin/env bash
# CARE/DARE solve time for the cart-pole balance problem (n = 4, m = 1): regulus (criterion,
# crates/regulus/benches/riccati.rs) next to SciPy (tools/bench_riccati_scipy.py), same matrices
# (tests/fixtures/riccati/balance.json), same run; prints both times and the ratio.
#
# Usage: tools/bench_riccati.sh
#   PYTHON   a Python with numpy and scipy (default: python3)
#   CARGO_TARGET_DIR is honoured (criterion's results are read from <target>/criterion).
#
# Rust "best" is the fastest criterion sample (time / iterations), "median" criterion's median
# estimate; SciPy "best"/"median" are over timeit repeats. Both sides run single-threaded.
set -euo pipefail
cd "$(dirname "$0")/.."
PYTHON=${PYTHON:-python3}

echo "machine: $(lscpu | grep 'Model name' | sed 's/Model name: *//')"
cargo bench -p regulus --bench riccati -- --noplot
target=$(cargo metadata --format-version 1 --no-deps | "$PYTHON" -c 'import json,sys; print(json.load(sys.stdin)["target_directory"])')
scipy_json=$("$PYTHON" tools/bench_riccati_scipy.py --json)

TARGET="$target" SCIPY_JSON="$scipy_json" "$PYTHON" - <<'PY'
import json, os
target = os.environ["TARGET"]
scipy = json.loads(os.environ["SCIPY_JSON"])
print(f"\nSciPy {scipy['scipy']}, numpy {scipy['numpy']}")
print(f"{'problem':<18} {'regulus best':>13} {'median':>9} {'SciPy best':>11} {'median':>9} {'ratio best':>11} {'median':>7}")
for name in ("care_cartpole_n4", "dare_cartpole_n4"):
    base = os.path.join(target, "criterion", "riccati", name, "new")
    with open(os.path.join(base, "estimates.json")) as f:
        median = json.load(f)["median"]["point_estimate"] / 1e3
    with open(os.path.join(base, "sample.json")) as f:
        s = json.load(f)
    best = min(t / i for t, i in zip(s["times"], s["iters"])) / 1e3
    py = scipy[name]
    print(f"{name:<18} {best:>10.1f} us {median:>6.1f} us {py['best_us']:>8.1f} us {py['median_us']:>6.1f} us"
          f" {py['best_us'] / best:>10.1f}x {py['median_us'] / median:>6.1f}x")
print("ratio = SciPy time / regulus time")
PY
