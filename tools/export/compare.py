"""Feeds 1,000 random observations and states to an exported controller's harness (a command,
e.g. under qemu-arm-static) and compares its actions with the Rust policy's: the largest
difference in physical units, which must be at most 1e-5.

python tools/export/compare.py --obs-dim N --state-dim M [--hybrid] RUN_DIR -- COMMAND ...
"""
import argparse
import os
import subprocess
import sys
import tempfile

import numpy as np

import regulus


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("run")
    parser.add_argument("--hybrid", action="store_true")
    parser.add_argument("--obs-dim", type=int, required=True)
    parser.add_argument("--state-dim", type=int, required=True)
    parser.add_argument("command", nargs=argparse.REMAINDER)
    args = parser.parse_args()
    command = [c for c in args.command if c != "--"]
    policy = regulus.load(args.run, hybrid=args.hybrid)
    with tempfile.TemporaryDirectory() as tmp:
        info = regulus.export(args.run, "onnx", os.path.join(tmp, "p.onnx"), hybrid=args.hybrid)
    low, high, scale, offset = (np.asarray(info[k]) for k in ("action_low", "action_high", "action_scale", "action_offset"))
    rng = np.random.default_rng(11)
    worst = 0.0
    for mode, width, predict in (("obs", args.obs_dim, lambda x: policy.predict(x)[0]), ("state", args.state_dim, policy.predict_state)):
        inputs = rng.uniform(-2.0 if mode == "obs" else -4.0, 2.0 if mode == "obs" else 4.0,
                             size=(1000, width)).astype(np.float32)
        result = subprocess.run(command + [mode], input=inputs.tobytes(), capture_output=True, check=True)
        got = np.frombuffer(result.stdout, dtype=np.float32).reshape(1000, -1).astype(np.float64)
        want = np.array([np.clip(predict(x.astype(np.float64)), low, high) * scale + offset for x in inputs])
        worst = max(worst, float(np.abs(got - want).max()))
    print(f"max |C - Rust| over 2 x 1000 inputs: {worst:.3g}")
    sys.exit(0 if worst <= 1e-5 else 1)


if __name__ == "__main__":
    main()
