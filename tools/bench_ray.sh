#!/usr/bin/env bash
# Ray's overhead on this machine: the quick reproduction's wall clock with the local runner
# (one worker per core) against the same reproduction as Ray tasks (python -m
# regulus.reproduce --ray, a local Ray with every core), one after the other, and whether
# their reports and data are the same bytes.
#
# Usage: tools/bench_ray.sh PYTHON [reproduce flags, default --quick]
#   PYTHON: an interpreter with the regulus wheel and ray[tune] installed.
set -euo pipefail
cd "$(dirname "$0")/.."
python=${1:?give the Python that has regulus and ray installed}
shift
flags=("$@")
[ ${#flags[@]} -gt 0 ] || flags=(--quick)
cargo build --release -q -p regulus-cli
bin=$PWD/target/release/regulus
scratch=$(mktemp -d)
trap 'rm -rf "$scratch"' EXIT
echo "machine: $(lscpu | grep 'Model name' | sed 's/Model name: *//'), $(nproc) cores, load $(cut -d' ' -f1-3 /proc/loadavg)"
start=$(date +%s.%N)
"$bin" reproduce "${flags[@]}" --out "$scratch/local" > "$scratch/local.log" 2>&1
local_s=$(echo "$(date +%s.%N) - $start" | bc)
start=$(date +%s.%N)
REGULUS=$bin "$python" -m regulus.reproduce --ray "${flags[@]}" --out "$scratch/ray" > "$scratch/ray.log" 2>&1
ray_s=$(echo "$(date +%s.%N) - $start" | bc)
same=yes
for f in REPORT.md summary.json; do cmp -s "$scratch/local/$f" "$scratch/ray/$f" || same="no ($f differs)"; done
diff -rq "$scratch/local/data" "$scratch/ray/data" > /dev/null || same="no (data/ differs)"
printf 'local runner %.0f s, Ray %.0f s: Ray/local %.3f; same report and data: %s\n' \
    "$local_s" "$ray_s" "$(echo "$ray_s / $local_s" | bc -l)" "$same"
tail -1 "$scratch/local.log"
