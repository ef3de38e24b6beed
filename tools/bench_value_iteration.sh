#!/usr/bin/env bash
# Value-iteration sweeps/s on the 100x100 gridworld (tests/fixtures/mdp/grid100.txt):
# the Rust bench (crates/regulus/benches/value_iteration.rs) and the vectorized NumPy version
# (tools/bench_value_iteration_numpy.py) in the same run, then their ratio. Both print
# Σ V after 100 sweeps; they must agree, or the two are not solving the same MDP.
#
# Usage: tools/bench_value_iteration.sh   (PYTHON=/path/to/python to pick the interpreter;
#        default /tmp/toolsvenv/bin/python, else python3)
set -euo pipefail
cd "$(dirname "$0")/.."
PYTHON="${PYTHON:-/tmp/toolsvenv/bin/python}"
[ -x "$PYTHON" ] || PYTHON=python3

rust_out=$(cargo bench -q -p regulus --bench value_iteration -- --warm-up-time 1 --measurement-time 3 2>&1)
echo "$rust_out" | grep -E "rust_vi_sweeps_per_s|time:|thrpt:" || { echo "$rust_out"; exit 1; }
numpy_out=$("$PYTHON" tools/bench_value_iteration_numpy.py)
echo "$numpy_out"

rust=$(echo "$rust_out" | awk '/^rust_vi_sweeps_per_s/ {print $2}')
rust_sum=$(echo "$rust_out" | awk '/^rust_vi_sweeps_per_s/ {print $4}')
numpy=$(echo "$numpy_out" | awk '{print $2}')
numpy_sum=$(echo "$numpy_out" | awk '{print $4}')
awk -v a="$rust_sum" -v b="$numpy_sum" 'BEGIN { d = a - b; if (d < 0) d = -d;
  if (d > 1e-6) { printf "checksums differ: rust %s numpy %s\n", a, b; exit 1 } }'
awk -v r="$rust" -v n="$numpy" 'BEGIN { printf "rust / numpy = %.1fx (rust %.0f sweeps/s, numpy %.0f sweeps/s)\n", r / n, r, n }'
echo "machine: $(lscpu | grep 'Model name' | sed 's/Model name: *//')"
