#!/usr/bin/env bash
# Wall-clock of 500,000 steps of A2C on CartPole-v1, regulus next to Stable-Baselines3, on the
# same machine in the same run, with the same hyperparameters (rl-baselines3-zoo's: SB3's A2C
# defaults plus n_envs 8 and ent_coef 0; regulus's preset configs/CartPole-v1.a2c.toml, SB3's
# in tools/bench_a2c_sb3.py), and the final return of each (10 deterministic episodes); prints
# a table with the ratio of times and its median, and writes the raw results to
# out/bench-a2c/results.json. With CURVES=1, instead: the learning curves of both, and the
# equivalence figure out/bench-a2c/a2c_cartpole_sb3.png with its summary
# out/bench-a2c/equivalence.txt (tools/plot_a2c_sb3.py).
#
# Usage: tools/bench_a2c_sb3.sh [SEED ...]            (default seeds: 0 1 2)
#        CURVES=1 tools/bench_a2c_sb3.sh [SEED ...]
#   VENV     the venv with stable-baselines3. Default: .venv-bench under the repo if it has
#            SB3, else the first ~/.cache/regulus-ci/venv-*/ that has it (CI's), else
#            .venv-bench is created with `pip install stable-baselines3 gymnasium` (PyPI's
#            Linux torch is a CUDA build: ~2.5 GB of wheels, ~5.5 GB on disk; CPU only here).
#   PYTHON   the Python that creates a venv (default: python3)
#   STEPS    env steps per run (default: 500000, the preset's; smaller only to try the script)
#   CARGO_TARGET_DIR is honoured.
# CURVES=1 also needs matplotlib: from $VENV when it has it, else from .venv-bench, into
# which it is pip-installed (with numpy, pillow and fonttools: ~200 MB on disk) when missing.
#
# The binary is copied to a temporary directory, with a snapshot of the preset beside it in
# configs/, and regulus runs from there (a preset in the working directory's configs/ wins),
# so that a rebuild or an edit of configs/ while the runs go on cannot change them.
#
# Timings. Per seed the two sides run back to back, their order alternating from seed to
# seed, so that drifting machine load hits both alike. Both run on one thread, and on one core
# (`taskset -c 0`, where taskset is there). Timed: training alone. regulus: `regulus train
# --env CartPole-v1 --agent a2c --steps $STEPS` (the preset's 500,000 unless STEPS says
# otherwise) with `--set loop.eval_every=0` (SB3 evaluates nothing during
# training here) and `--set loop.checkpoint_every=0` (no periodic checkpoint; the final one
# and the run's CSV logs are still inside the timed seconds; SB3 writes nothing); its seconds
# are those of the summary line, taken as steps / (steps/s) for more digits than its "in X s",
# then `regulus eval --episodes 10`. SB3: `model.learn(500000)` with no callback, timed with
# time.perf_counter, then `evaluate_policy` over 10 deterministic episodes. CPU seconds (user +
# system) of each side too: regulus's from bash's `time` over the whole process (start-up and
# drawing training.png after the loop included), SB3's from time.process_time around learn().
# On a loaded machine CPU seconds move less than wall-clock. ~2 min per seed on a 2-core
# machine (SB3 ~1.5 min, regulus ~10 s).
#
# Curves (CURVES=1, not timed). Per seed, SB3 with `--curve` (10 deterministic episodes on a
# separate env every 10,000 env steps, after that rollout's gradient step; see
# tools/bench_a2c_sb3.py) and regulus with `--set loop.eval_every=10000 --set
# loop.eval_episodes=10 --set loop.checkpoint_every=0` (its evaluations.csv: the same
# schedule, also after the gradient step; a periodic checkpoint would restart the episodes, so
# it is off as in the timed runs). Both sides' evaluations leave training as it is, so the
# final returns equal the timed runs'. The curves go to out/bench-a2c/curves/ (sb3-seedS.json,
# regulus-seedS.csv, regulus-seedS-final.json), then tools/plot_a2c_sb3.py draws the figure:
# each side's mean over the seeds with its min-max band, and at each evaluation step whether
# regulus's mean lies inside SB3's band. ~3 min per seed.
set -euo pipefail
cd "$(dirname "$0")/.."
ROOT=$PWD
PYTHON=${PYTHON:-python3}
CURVES=${CURVES:-0}
OUTDIR=$ROOT/out/bench-a2c
STEPS=${STEPS:-500000}
SEEDS=("$@")
[ ${#SEEDS[@]} -gt 0 ] || SEEDS=(0 1 2)

. tools/lib/sb3_venv.sh
find_sb3_venv

if [ "$CURVES" = 1 ]; then
    has_mpl() { "$1/bin/python" -c 'import matplotlib' 2>/dev/null; }
    PLOT_VENV=$VENV
    if ! has_mpl "$PLOT_VENV"; then
        PLOT_VENV=$ROOT/.venv-bench
        if ! has_mpl "$PLOT_VENV"; then
            echo "installing matplotlib into $PLOT_VENV ..." >&2
            [ -x "$PLOT_VENV/bin/python" ] || "$PYTHON" -m venv "$PLOT_VENV"
            "$PLOT_VENV/bin/pip" install -q matplotlib
        fi
    fi
    echo "python with matplotlib: $PLOT_VENV/bin/python" >&2
fi

model_name=$(lscpu | sed -n 's/^Model name: *//p')
cpu_family=$(lscpu | sed -n 's/^CPU family: *//p')
cpu_model=$(lscpu | sed -n 's/^Model: *//p')
cpu_flags=$(lscpu | sed -n 's/^Flags: *//p' | tr ' ' '\n' | grep -x -E 'avx2|fma|avx512f' | sort | tr '\n' ' ' | sed 's/ $//')
echo "machine: $model_name (family $cpu_family, model $cpu_model; $cpu_flags), $(nproc) cores, load $(cut -d' ' -f1-3 /proc/loadavg)" >&2

cargo build --release -q -p regulus-cli
target=$(cargo metadata --format-version 1 --no-deps \
    | "$VENV/bin/python" -c 'import json,sys; print(json.load(sys.stdin)["target_directory"])')
work=$(mktemp -d /tmp/regulus-bench-a2c.XXXXXX)
trap 'rm -rf "$work"' EXIT
# A copy, so that a rebuild while the runs go on cannot change the binary under them; the
# preset beside it in configs/, and regulus run from $work, for the same reason.
cp "$target/release/regulus" "$work/regulus"
mkdir "$work/configs"
cp configs/CartPole-v1.a2c.toml "$work/configs/"
bin=$work/regulus
regulus_version=$("$bin" --version 2>/dev/null || echo regulus)
rustc_version=$(rustc --version)
commit=$(git rev-parse --short HEAD 2>/dev/null || echo unknown)
if [ -n "$(git status --porcelain -- crates configs 2>/dev/null)" ]; then commit="$commit+changes"; fi
echo "$regulus_version ($commit), $rustc_version" >&2

PIN=()
if command -v taskset >/dev/null && taskset -c 0 true 2>/dev/null; then PIN=(taskset -c 0); fi
echo "pinning: ${PIN[*]:-none}" >&2
results=$work/results
: >"$results"
cd "$work"

# regulus SEED [--set KEY=VALUE ...]: trains into $work/regulus-SEED, appends one line to
# $results: "regulus SEED SECONDS CPU_SECONDS EVAL_JSON".
run_regulus() {
    local seed=$1 out="$work/regulus-$1" summary secs cpu
    shift
    rm -rf "$out"
    # bash's `time` gives the process's CPU seconds (user + system: training, plus start-up,
    # reading the config and drawing training.png after the timed loop).
    { TIMEFORMAT='%U %S'; time "${PIN[@]}" "$bin" train --env CartPole-v1 --agent a2c \
        --seed "$seed" --steps "$STEPS" --quiet "$@" --out "$out" >"$work/train.log" 2>&1; } 2>"$work/cpu"
    grep -q 'using the preset configs/CartPole-v1.a2c.toml' "$work/train.log" \
        || { echo "regulus did not use the preset:" >&2; cat "$work/train.log" >&2; exit 1; }
    summary=$(grep ' steps, .* in ' "$work/train.log")
    cpu=$(awk '{print $1 + $2}' "$work/cpu")
    echo "  regulus: $summary; cpu $cpu s" >&2
    # steps / (steps/s): the seconds with more digits than the line's "in X s".
    secs=$(sed -E 's/^([0-9]+) steps, .* \(([0-9.]+) steps\/s\).*/\1 \2/' <<<"$summary" \
        | awk '{printf "%.4f", $1 / $2}')
    echo "regulus $seed $secs $cpu $("$bin" eval --run "$out" --episodes 10 --json)" >>"$results"
}

# sb3 SEED [ARG ...]: appends one line to $results: "sb3 SEED - - JSON".
run_sb3() {
    local seed=$1 line
    shift
    line=$("${PIN[@]}" "$VENV/bin/python" "$ROOT/tools/bench_a2c_sb3.py" --seed "$seed" \
        --steps "$STEPS" --episodes 10 "$@")
    echo "  sb3: $(cut -c1-300 <<<"$line")" >&2
    echo "sb3 $seed - - $line" >>"$results"
}

mkdir -p "$OUTDIR"
if [ "$CURVES" = 1 ]; then
    mkdir -p "$OUTDIR/curves"
    rm -f "$OUTDIR"/curves/sb3-seed*.json "$OUTDIR"/curves/regulus-seed*
    for seed in "${SEEDS[@]}"; do
        echo "curves, seed $seed ..." >&2
        run_sb3 "$seed" --curve --curve-every 10000 --curve-episodes 10
        tail -n 1 "$results" | cut -d' ' -f5- >"$OUTDIR/curves/sb3-seed$seed.json"
        run_regulus "$seed" --set loop.eval_every=10000 --set loop.eval_episodes=10 \
            --set loop.checkpoint_every=0
        cp "$work/regulus-$seed/evaluations.csv" "$OUTDIR/curves/regulus-seed$seed.csv"
        tail -n 1 "$results" | cut -d' ' -f5- >"$OUTDIR/curves/regulus-seed$seed-final.json"
    done
    "$PLOT_VENV/bin/python" "$ROOT/tools/plot_a2c_sb3.py" "$OUTDIR"
    exit 0
fi

i=0
for seed in "${SEEDS[@]}"; do
    echo "seed $seed ..." >&2
    if [ $((i % 2)) -eq 0 ]; then run_regulus "$seed" --set loop.eval_every=0 --set loop.checkpoint_every=0; run_sb3 "$seed"
    else run_sb3 "$seed"; run_regulus "$seed" --set loop.eval_every=0 --set loop.checkpoint_every=0; fi
    i=$((i + 1))
done

RESULTS="$results" OUT_JSON="$OUTDIR/results.json" MODEL_NAME="$model_name" \
CPU_FAMILY="$cpu_family" CPU_MODEL="$cpu_model" CPU_FLAGS="$cpu_flags" NPROC="$(nproc)" \
REGULUS_VERSION="$regulus_version" COMMIT="$commit" RUSTC_VERSION="$rustc_version" \
PIN="${PIN[*]:-none}" STEPS="$STEPS" "$VENV/bin/python" - <<'PY'
import json, os, statistics
env = os.environ
rows, versions, order = {}, None, []
with open(env["RESULTS"]) as f:
    for line in f:
        side, seed, secs, cpu, text = line.rstrip("\n").split(" ", 4)
        r = json.loads(text)
        seed = int(seed)
        row = rows.setdefault(seed, {"seed": seed, "first": side})
        if side == "regulus":
            row["regulus"] = {"seconds": float(secs), "cpu_seconds": float(cpu), "eval": r}
        else:
            row["sb3"] = r
            versions = r
steps = int(env["STEPS"])
print(f"\nstable-baselines3 {versions['stable_baselines3']}, torch {versions['torch']} (CPU, "
      f"{versions['threads']} thread), gymnasium {versions['gymnasium']}, numpy "
      f"{versions['numpy']}, Python {versions['python']}; {env['REGULUS_VERSION']} "
      f"({env['COMMIT']}), {env['RUSTC_VERSION']}; pinned: {env['PIN']}")
print(f"machine: {env['MODEL_NAME']} (family {env['CPU_FAMILY']}, model {env['CPU_MODEL']}; "
      f"{env['CPU_FLAGS']}), {env['NPROC']} cores")
print("| seed | first | regulus s (CPU s) | regulus final return | SB3 s (CPU s) | SB3 final return "
      "| ratio | CPU ratio |")
print("|---:|---|---:|---:|---:|---:|---:|---:|")
ratios, cpu_ratios = [], []
for seed, r in sorted(rows.items()):
    g, s = r["regulus"], r["sb3"]
    r["ratio"] = s["seconds"] / g["seconds"]
    r["cpu_ratio"] = s["cpu_seconds"] / g["cpu_seconds"]
    ratios.append(r["ratio"])
    cpu_ratios.append(r["cpu_ratio"])
    print(f"| {seed} | {r['first']} | {g['seconds']:.2f} ({g['cpu_seconds']:.2f}) "
          f"| {g['eval']['mean_return']:.1f} ± {g['eval']['std_return']:.1f} "
          f"| {s['seconds']:.1f} ({s['cpu_seconds']:.1f}) "
          f"| {s['mean_return']:.1f} ± {s['std_return']:.1f} "
          f"| {r['ratio']:.1f}x | {r['cpu_ratio']:.1f}x |")
median, cpu_median = statistics.median(ratios), statistics.median(cpu_ratios)
print(f"median ratio (SB3 seconds / regulus seconds): {median:.1f}x wall-clock, "
      f"{cpu_median:.1f}x CPU")
print(f"final return: mean ± std over 10 deterministic episodes after {steps:,} training steps")
out = {
    "benchmark": "A2C on CartPole-v1, regulus vs stable-baselines3, training time",
    "steps": steps,
    "machine": {"model_name": env["MODEL_NAME"], "cpu_family": env["CPU_FAMILY"],
                "model": env["CPU_MODEL"], "flags": env["CPU_FLAGS"].split(),
                "cores": int(env["NPROC"]), "pinned": env["PIN"]},
    "regulus": {"version": env["REGULUS_VERSION"], "commit": env["COMMIT"],
                "rustc": env["RUSTC_VERSION"]},
    "sb3": {k: versions[k] for k in ("stable_baselines3", "torch", "gymnasium", "numpy", "python", "threads")},
    "runs": [rows[s] for s in sorted(rows)],
    "median_ratio": median,
    "median_cpu_ratio": cpu_median,
}
with open(env["OUT_JSON"], "w") as f:
    json.dump(out, f, indent=1)
print(f"raw results: {env['OUT_JSON']}")
PY
