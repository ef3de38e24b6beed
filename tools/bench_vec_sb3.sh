#!/usr/bin/env bash
# Env steps/s of Pendulum-v1 under Stable-Baselines3, in one run: SB3's DummyVecEnv over
# Gymnasium's own env, DummyVecEnv over regulus's single envs, and regulus's native vector env
# through its SB3 adapter (regulus.sb3.RegulusSb3VecEnv), with Gymnasium's SyncVectorEnv and
# regulus.RegulusVectorEnv for reference; raw stepping for n_envs = 1, 8, 64 and inside
# PPO.learn (16k steps, n_envs = 8, one torch thread). Prints tables with the ratios;
# tools/bench_vec_sb3.py says what is timed.
#
# Usage: tools/bench_vec_sb3.sh [ARGS of tools/bench_vec_sb3.py]     (~3 min on 2 cores)
#   VENV     the venv with stable-baselines3 (default: .venv-bench under the repo, git-ignored,
#            shared with tools/bench_dqn_sb3.sh); created with `pip install stable-baselines3
#            gymnasium` when it has no SB3 (PyPI's torch is a CUDA build: a ~2.5 GB download,
#            ~5.4 GB on disk; the benchmark uses the CPU only). maturin is added to it, and the
#            regulus package is built into it with `maturin develop --release`.
#   PYTHON   the Python that creates the venv (default: python3)
#   CARGO_TARGET_DIR is honoured.
set -euo pipefail
cd "$(dirname "$0")/.."
PYTHON=${PYTHON:-python3}
VENV=${VENV:-.venv-bench}

if ! "$VENV/bin/python" -c 'import stable_baselines3, torch, gymnasium' 2>/dev/null; then
    echo "installing stable-baselines3 and gymnasium into $VENV (torch: ~2.5 GB download) ..." >&2
    "$PYTHON" -m venv "$VENV"
    "$VENV/bin/pip" install -q stable-baselines3 gymnasium
fi
if ! "$VENV/bin/python" -c 'import maturin' 2>/dev/null; then
    "$VENV/bin/pip" install -q "maturin>=1.5,<2"
fi
venv_abs=$(cd "$VENV" && pwd)
echo "building the regulus package into $VENV (maturin develop --release) ..." >&2
log=$(mktemp)
trap 'rm -f "$log"' EXIT
if ! (export VIRTUAL_ENV="$venv_abs" PATH="$venv_abs/bin:$PATH" && cd crates/regulus-py \
        && maturin develop --release --quiet) >"$log" 2>&1; then
    cat "$log" >&2
    echo "error: maturin develop failed" >&2
    exit 1
fi

echo "machine: $(lscpu | grep 'Model name' | sed 's/Model name: *//'), $(nproc) cores, load average $(cut -d' ' -f1-3 /proc/loadavg)"
"$VENV/bin/python" tools/bench_vec_sb3.py "$@"
echo "load average after: $(cut -d' ' -f1-3 /proc/loadavg)"
