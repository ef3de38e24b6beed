#!/usr/bin/env bash
# The exported C on other processors: for TD3 policies of the thesis's 2×128 networks and of
# 2×64 (pendulum swing-up, alone and as the hybrid with the LQR), build the C for a
# Cortex-M4F with Debian's gcc-arm-none-eabi and report flash (text + data), static RAM
# (data + bss) and the deepest stack of the entry points; then build it statically for
# 32-bit ARM Linux, run it under qemu-arm-static on 1,000 random observations and 1,000
# random states, and compare with the Rust policy (at most 1e-5 in physical units).
#
# tools/cross_export.sh [PYTHON]   PYTHON: an interpreter with the regulus wheel and numpy
# (default: the CI venv's). Installs the cross compilers and qemu with apt-get if missing.
# REGULUS=PATH uses that regulus binary instead of building the release one (CI passes the one
# `cargo test` built).
set -euo pipefail
cd "$(dirname "$0")/.."
python=${1:-$(ls -d "${REGULUS_CI_CACHE:-$HOME/.cache/regulus-ci}"/venv-*/bin/python 2>/dev/null | head -n 1)}
if [ -z "$python" ] || ! "$python" -c 'import regulus, numpy' 2>/dev/null; then
  echo "error: give a Python with the regulus wheel and numpy (e.g. the venv .ci/run makes)" >&2
  exit 1
fi
if ! command -v arm-none-eabi-gcc >/dev/null || ! command -v arm-linux-gnueabihf-gcc >/dev/null \
    || ! command -v qemu-arm-static >/dev/null; then
  echo "installing gcc-arm-none-eabi, gcc-arm-linux-gnueabihf and qemu-user-static ..."
  sudo_=$([ "$(id -u)" = 0 ] && echo "" || echo sudo)
  $sudo_ apt-get update -q >/dev/null
  DEBIAN_FRONTEND=noninteractive $sudo_ apt-get install -y -q gcc-arm-none-eabi gcc-arm-linux-gnueabihf \
    libc6-dev-armhf-cross qemu-user-static >/dev/null
fi
regulus=${REGULUS:-}
if [ -z "$regulus" ]; then
  cargo build --release -q -p regulus-cli
  regulus=target/release/regulus
fi
out=target/cross-export
rm -rf "$out"
mkdir -p "$out"
m4_flags=(-std=c99 -mcpu=cortex-m4 -mthumb -mfloat-abi=hard -mfpu=fpv4-sp-d16 -Os
          -Wall -Wextra -Werror -pedantic -fstack-usage)
printf '| network | controller | flash (text + data) | static RAM (data + bss) | stack | max abs diff under qemu-arm |\n'
printf '|---|---|---|---|---|---|\n'
for hidden in 64 128; do
  run="$out/td3-$hidden"
  "$regulus" train --env pendulum-swingup --agent td3 --set "td3.hidden=[$hidden, $hidden]" \
    --set loop.total_steps=1200 --set loop.learning_starts=200 --set loop.eval_every=0 \
    --out "$run" >/dev/null 2>&1
  for kind in policy hybrid; do
    dir="$out/$hidden-$kind"
    mkdir -p "$dir"
    flag=$([ "$kind" = hybrid ] && echo --hybrid || true)
    "$regulus" export --run "$run" --format c $flag --out "$dir/policy" >/dev/null
    arm-none-eabi-gcc "${m4_flags[@]}" -c "$dir/policy.c" -o "$dir/policy.o"
    read -r text data bss _ < <(arm-none-eabi-size "$dir/policy.o" | tail -n 1)
    # The deepest chain is an entry point plus what it calls (network and lqr are static).
    stack=$(awk -F'\t' '{split($1, a, ":"); s[a[length(a)]] = $2} END {
      n = s["network"] + 0; l = s["lqr"] + 0;
      print s["regulus_policy_act_state"] + s["regulus_policy_act"] + (n > l ? n : l) }' "$dir"/policy.su)
    arm-linux-gnueabihf-gcc -std=c99 -O2 -static -I "$dir" tools/export/harness.c "$dir/policy.c" \
      -o "$dir/harness" -lm
    dims=$(awk '/define REGULUS_POLICY_(OBS|STATE)_DIM/ {printf "%s ", $3}' "$dir/policy.h")
    read -r obs_dim state_dim <<<"$dims"
    hyb=$([ "$kind" = hybrid ] && echo --hybrid || true)
    diff=$("$python" tools/export/compare.py --obs-dim "$obs_dim" --state-dim "$state_dim" $hyb "$run" \
      -- qemu-arm-static "$dir/harness")
    printf '| 2×%s | %s | %d B | %d B | %d B | %s |\n' "$hidden" "$kind" $((text + data)) $((data + bss)) \
      "$stack" "${diff##*: }"
  done
done
