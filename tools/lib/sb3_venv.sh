# Sourced by the tools/bench_*_sb3.sh scripts: `find_sb3_venv` sets $VENV to a venv with
# stable-baselines3, torch and gymnasium, unless $VENV is set already: .venv-bench under the
# repo if it has them, else the first ~/.cache/regulus-ci/venv-*/ that does (CI's), else
# .venv-bench made with `pip install stable-baselines3 gymnasium` (PyPI's torch, with its CUDA
# libraries: ~2.5 GB). $PYTHON (default python3) makes the venv. $VENV ends up absolute.

has_sb3() { "$1/bin/python" -c 'import stable_baselines3, torch, gymnasium' 2>/dev/null; }

find_sb3_venv() {
    if [ -z "${VENV:-}" ]; then
        VENV=.venv-bench
        if ! has_sb3 "$VENV"; then
            for v in "$HOME"/.cache/regulus-ci/venv-*; do
                if [ -d "$v" ] && has_sb3 "$v"; then VENV=$v; break; fi
            done
        fi
    fi
    if ! has_sb3 "$VENV"; then
        echo "installing stable-baselines3 and gymnasium into $VENV (torch: ~2.5 GB download) ..." >&2
        "${PYTHON:-python3}" -m venv "$VENV"
        "$VENV/bin/pip" install -q stable-baselines3 gymnasium
    fi
    VENV=$(cd "$VENV" && pwd)
    echo "python with stable-baselines3: $VENV/bin/python" >&2
}
