#!/usr/bin/env bash
# Inference time per action, batch 1, one thread, side by side: the Rust policy
# (examples/act_timing.rs), the exported C (cc -O2, tools/export/bench_harness.c) and the
# exported ONNX under ONNX Runtime (from Python), for TD3 actors of 2×64 and 2×128 on the
# pendulum swing-up. Three rounds, alternating the three; prints each round.
#
# tools/bench_export.sh [PYTHON]   PYTHON: an interpreter with onnxruntime (default: the CI venv's)
set -euo pipefail
cd "$(dirname "$0")/.."
python=${1:-$(ls -d "${REGULUS_CI_CACHE:-$HOME/.cache/regulus-ci}"/venv-*/bin/python 2>/dev/null | head -n 1)}
cargo build --release -q -p regulus-cli
cargo build --release -q -p regulus --example act_timing
out=target/bench-export
rm -rf "$out"
mkdir -p "$out"
lscpu | grep -E 'Model name|CPU family|^Model:' | tr -s ' '
for hidden in 64 128; do
  run="$out/td3-$hidden"
  target/release/regulus train --env pendulum-swingup --agent td3 --set "td3.hidden=[$hidden, $hidden]" \
    --set loop.total_steps=1200 --set loop.learning_starts=200 --set loop.eval_every=0 --out "$run" >/dev/null 2>&1
  mkdir -p "$out/$hidden"
  target/release/regulus export --run "$run" --format c --out "$out/$hidden/policy" >/dev/null
  target/release/regulus export --run "$run" --format onnx --out "$out/$hidden.onnx" >/dev/null
  cc -std=c99 -O2 -I "$out/$hidden" tools/export/bench_harness.c "$out/$hidden/policy.c" -o "$out/bench-$hidden" -lm
  echo "2×$hidden files: $(stat -c '%n %s B' "$out/$hidden.onnx" "$out/$hidden/policy.c" "$out/$hidden/policy.h" | tr '\n' ';')"
  for round in 1 2 3; do
    echo "2×$hidden round $round: rust $(target/release/examples/act_timing "$run" | cut -d' ' -f1) ns," \
      "C $("$out/bench-$hidden" | cut -d' ' -f1) ns," \
      "onnxruntime $("$python" tools/export/bench_onnx.py "$out/$hidden.onnx" | cut -d' ' -f1) ns"
  done
done
