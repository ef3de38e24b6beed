#!/usr/bin/env bash
# RLtools built from source against regulus, side by side on this machine: TD3 on Pendulum-v1
# in RLtools' own benchmark configuration (2×64 ReLU, batch 100, 10 000 steps, no evaluation),
# the two programs run alternately ROUNDS times, one thread each.
#
# RLtools is built the way its README builds the Pendulum TD3 example, one compiler command
# (its CMake fetches dependencies from the network): its benchmark.cpp with Debian's OpenBLAS,
# evaluation, HDF5 and TensorBoard disabled, -O3 -march=native -ffast-math, as its CMakeLists'
# benchmark target. regulus runs its td3_rltools bench (crates/regulus/benches/td3_rltools.rs,
# the same configuration, in-process with no run directory).
#
# Usage: RLTOOLS_SRC=DIR tools/bench_rltools.sh [ROUNDS]    (default 5 rounds, ~1 min)
#   DIR: a checkout of rl-tools/rl-tools (measured at commit 9acdf5c8). Installs g++ and
#   libopenblas-dev with apt-get if missing. Prints the machine, each round's seconds (wall
#   clock of each process) and the median ratio.
set -euo pipefail
cd "$(dirname "$0")/.."
. tools/lib/acceptance.sh
rounds=${1:-5}
src=${RLTOOLS_SRC:-}
if [ -z "$src" ] || [ ! -f "$src/src/rl/environments/pendulum/td3/cpu/benchmark.cpp" ]; then
  echo "error: set RLTOOLS_SRC to a checkout of rl-tools/rl-tools (its src/rl/environments/pendulum/td3/cpu/benchmark.cpp)" >&2
  exit 1
fi
have_cblas() { [ -e /usr/include/x86_64-linux-gnu/cblas.h ] || [ -e /usr/include/cblas.h ]; }
if ! command -v g++ >/dev/null || ! have_cblas; then
  echo "installing g++ and libopenblas-dev ..." >&2
  sudo_=$([ "$(id -u)" = 0 ] && echo "" || echo sudo)
  $sudo_ apt-get update -q >/dev/null
  DEBIAN_FRONTEND=noninteractive $sudo_ apt-get install -y -q g++ libopenblas-dev >/dev/null
fi
out=target/rltools
mkdir -p "$out"
rlt="$out/pendulum_td3_benchmark"
echo "building RLtools' benchmark.cpp ($(cd "$src" && git rev-parse --short HEAD 2>/dev/null || echo 'no git')) ..." >&2
g++ -std=c++17 -O3 -march=native -ffast-math -I "$src/include" \
  -DRL_TOOLS_BACKEND_ENABLE_OPENBLAS -DRL_TOOLS_DISABLE_HDF5 -DRL_TOOLS_DISABLE_TENSORBOARD \
  -DRL_TOOLS_RL_ENVIRONMENTS_PENDULUM_DISABLE_EVALUATION -DRL_TOOLS_NN_DISABLE_GENERIC_FORWARD_BACKWARD \
  "$src/src/rl/environments/pendulum/td3/cpu/benchmark.cpp" -o "$rlt" -lopenblas -lpthread
bin=$(cargo bench -q -p regulus --bench td3_rltools --no-run --message-format=json \
    | python3 -c 'import json,sys
for line in sys.stdin:
    m = json.loads(line)
    if m.get("reason") == "compiler-artifact" and m["target"]["name"] == "td3_rltools" and m.get("executable"):
        print(m["executable"])')
print_machine
lscpu | grep -E '^(CPU family|Model):' | tr -s ' ' | paste -sd' ' >&2
# One BLAS thread: OpenBLAS would otherwise start one per core.
OPENBLAS_NUM_THREADS=1 python3 - "$rounds" "$rlt" "$bin" <<'PY'
import json, statistics, subprocess, sys, time
rounds, rlt, reg = int(sys.argv[1]), sys.argv[2], sys.argv[3]
def timed(cmd):
    t = time.perf_counter()
    out = subprocess.run(cmd, check=True, capture_output=True, text=True).stdout
    return time.perf_counter() - t, out
rows = []
print("| round | RLtools s | regulus s | regulus final return | ratio |")
print("|---|---:|---:|---:|---:|")
for r in range(rounds):
    # Alternate which one goes first, so neither always follows the other.
    order = [("rlt", [rlt]), ("reg", [reg, "--seed", str(r), "--steps", "10000"])]
    if r % 2:
        order.reverse()
    got = {}
    for name, cmd in order:
        got[name] = timed(cmd)
    final = json.loads(got["reg"][1])["final_return"]
    ratio = got["rlt"][0] / got["reg"][0]
    rows.append((got["rlt"][0], got["reg"][0], ratio))
    print(f"| {r} | {got['rlt'][0]:.2f} | {got['reg'][0]:.2f} | {final:.1f} | {ratio:.2f}× |")
print(f"\nmedian: RLtools {statistics.median(x[0] for x in rows):.2f} s, regulus "
      f"{statistics.median(x[1] for x in rows):.2f} s, regulus {statistics.median(x[2] for x in rows):.2f}× faster")
PY
