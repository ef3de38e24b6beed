#!/usr/bin/env bash
# Shows that a change to the code leaves training unchanged: every agent trains on one env at
# a small budget with a reference build and with the current tree, and the run directories'
# updates.csv, evaluations.csv, episodes.csv, warnings.csv and checkpoint.bin must be
# byte-identical. A second leg resumes the reference's half-way run with each build, so the
# current tree must also read the reference's checkpoints and continue them identically.
#
# Usage: tools/same_runs.sh REV         the reference is git revision REV (e.g. HEAD, main~3),
#                                       built in a temporary worktree
#        OLD_BIN=PATH tools/same_runs.sh   the reference is that regulus binary
#   OUT   where the runs go (default: out/same-runs; earlier runs there are removed)
#
# Checkpoints of different format versions (version 2 added the whole-file checksum) are
# compared section by section: header, agent and replay sections must be identical. The resume
# leg is skipped, and says so, when the current build refuses the reference's format. On-policy
# checkpoints (PPO): the third section held a one-slot replay buffer before the learner split
# and is empty after it, so a difference there alone is reported, not failed.
# When only the header differs, its differing run-state fields are named (still a failure):
# a reference older than 52fd787 draws a reset after the last step (so its rng differs) and
# saves neither the open episode nor the update log's open window.
# Exit status 0 when everything matches, 1 otherwise.
set -euo pipefail
cd "$(dirname "$0")/.."
ROOT=$PWD
OUT=${OUT:-out/same-runs}

if [ -z "${OLD_BIN:-}" ]; then
  REV=${1:?give a git revision to compare against, or set OLD_BIN}
  TREE=$(mktemp -d /tmp/regulus-ref.XXXXXX)
  git worktree add --detach -q "$TREE" "$REV"
  trap 'git -C "$ROOT" worktree remove --force "$TREE"; rm -rf "${BIN_DIR:-}"' EXIT
  echo "building the reference ($REV = $(git rev-parse --short "$REV")) in $TREE"
  cargo build --release -q -p regulus-cli --manifest-path "$TREE/Cargo.toml" --target-dir "$ROOT/target/same-runs-ref"
  OLD_BIN=$ROOT/target/same-runs-ref/release/regulus
fi
echo "building the current tree"
cargo build --release -q -p regulus-cli
# A copy, so that a rebuild while the runs go on cannot change the binary under them.
BIN_DIR=$(mktemp -d /tmp/regulus-same-runs.XXXXXX)
cp "$ROOT/target/release/regulus" "$BIN_DIR/regulus"
NEW_BIN=$BIN_DIR/regulus
[ -n "${TREE:-}" ] || trap 'rm -rf "$BIN_DIR"' EXIT

# agent env steps: one env per agent, small budgets, checkpoints and evaluations included.
RUNS=(
  "dqn CartPole-v1 3000"
  "ddpg Pendulum-v1 3000"
  "ddpg-per Pendulum-v1 3000"
  "td3 Pendulum-v1 3000"
  "sac Pendulum-v1 3000"
  "ppo Pendulum-v1 8192"
)
COMMON=(--seed 3 --quiet --set loop.learning_starts=500 --set loop.eval_every=1000
  --set loop.eval_episodes=2 --set loop.checkpoint_every=1000)

rm -rf "$OUT"
mkdir -p "$OUT"
for run in "${RUNS[@]}"; do
  read -r agent env steps <<<"$run"
  half=$((steps / 2))
  for side in old new; do
    bin=$OLD_BIN
    [ $side = new ] && bin=$NEW_BIN
    "$bin" train --env "$env" --agent "$agent" --steps "$steps" "${COMMON[@]}" --out "$OUT/$side/$agent" 2>/dev/null
  done
  # The resume leg: the reference trains half-way, then each build continues a copy of it.
  "$OLD_BIN" train --env "$env" --agent "$agent" --steps "$half" "${COMMON[@]}" --out "$OUT/half/$agent" 2>/dev/null
  for side in old new; do
    bin=$OLD_BIN
    [ $side = new ] && bin=$NEW_BIN
    mkdir -p "$OUT/resumed-$side"
    cp -r "$OUT/half/$agent" "$OUT/resumed-$side/$agent"
    if ! "$bin" train --resume "$OUT/resumed-$side/$agent" --steps "$steps" --quiet 2>"$OUT/resume.err"; then
      if grep -q "format version" "$OUT/resume.err"; then
        echo "resume leg skipped for $agent: the $side build reads another checkpoint format"
        : >"$OUT/resumed-$side/$agent/SKIPPED"
      else
        cat "$OUT/resume.err" >&2
        exit 1
      fi
    fi
  done
done

python3 - "$OUT" <<'EOF'
import pathlib, struct, sys

out = pathlib.Path(sys.argv[1])
FILES = ["updates.csv", "evaluations.csv", "episodes.csv", "warnings.csv", "checkpoint.bin"]

def sections(data):
    """The checkpoint's preamble (magic, version) and its header, agent and replay sections
    (3 × (u64 len, bytes)); a version 2 file's checksum after them is left out."""
    rest, parts = data[12:], []
    for _ in range(3):
        (n,) = struct.unpack("<Q", rest[:8])
        parts.append(rest[8 : 8 + n])
        rest = rest[8 + n :]
    return data[:12], parts

failed = False
for old_side, new_side in [("old", "new"), ("resumed-old", "resumed-new")]:
    for run in sorted((out / old_side).iterdir()):
        agent = run.name
        if (out / new_side / agent / "SKIPPED").exists():
            print(f"skipped {new_side}/{agent}: the builds read different checkpoint formats")
            continue
        for name in FILES:
            a, b = run / name, out / new_side / agent / name
            if not a.exists() and not b.exists():
                continue
            if a.exists() != b.exists():
                print(f"DIFFER  {new_side}/{agent}/{name}: present on one side only")
                failed = True
                continue
            x, y = a.read_bytes(), b.read_bytes()
            if x == y:
                print(f"same    {new_side}/{agent}/{name} ({len(x)} bytes)")
                continue
            if name == "checkpoint.bin":
                (hx, sx), (hy, sy) = sections(x), sections(y)
                if sx == sy:
                    print(f"same    {new_side}/{agent}/{name}: every section "
                          f"({sum(map(len, sx))} bytes; format version "
                          f"{struct.unpack('<I', hx[8:])[0]} -> {struct.unpack('<I', hy[8:])[0]})")
                    continue
                if sx[1:] == sy[1:] and sx[0] != sy[0]:
                    # The learners and buffers match; name the header's differing fields.
                    import json
                    ja, jb = json.loads(sx[0]), json.loads(sy[0])
                    sa, sb = ja.get("state", {}), jb.get("state", {})
                    keys = sorted(k for k in set(sa) | set(sb) if sa.get(k) != sb.get(k))
                    print(f"DIFFER  {new_side}/{agent}/{name}: agent and replay sections are the "
                          f"same; the header differs in {', '.join(keys) or 'its layout'}")
                    failed = True
                    continue
                if agent == "ppo" and sx[:2] == sy[:2]:
                    print(f"same    {new_side}/{agent}/{name}: header and agent sections "
                          f"({len(sx[0]) + len(sx[1])} bytes); replay section {len(sx[2])} -> {len(sy[2])} bytes")
                    continue
            print(f"DIFFER  {new_side}/{agent}/{name}")
            failed = True
sys.exit(1 if failed else 0)
EOF
