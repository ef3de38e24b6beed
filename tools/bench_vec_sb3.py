#!/usr/bin/env python3
"""Env steps per second of Pendulum-v1 under Stable-Baselines3, three ways, in one run.

    python tools/bench_vec_sb3.py [--rounds 3] [--min-s 1.0] [--ppo-steps 16384] [--ppo-rounds 1]

Sides (all Pendulum-v1, the same dynamics: regulus's is an exact port, checked by the tests):

* ``gym``: SB3's ``DummyVecEnv`` over ``gymnasium.make("Pendulum-v1")``, Gymnasium's own env;
* ``regulus-single``: ``DummyVecEnv`` over ``gymnasium.make("regulus/Pendulum-v1-v0")``, one
  Rust env per copy, stepped one at a time from Python;
* ``regulus-native``: ``regulus.sb3.RegulusSb3VecEnv("Pendulum-v1", n)``, all copies stepped
  in one call into Rust;
* for reference, with Gymnasium's vector API rather than SB3's: ``gym-sync``, Gymnasium's
  ``SyncVectorEnv`` over ``gymnasium.make("Pendulum-v1")``, and ``regulus-vector``,
  ``regulus.RegulusVectorEnv`` itself (what the adapter wraps).

Raw stepping: for n_envs = 1, 8 and 64 each side is reset with seed 0 and stepped with
uniform random actions, drawn before timing (a pool of 64 batches, reused in turn), in chunks
of 64 vector steps until ``--min-s`` seconds have passed (``time.perf_counter``); autoresets
are inside the time. ``--rounds`` rounds, the sides in a rotating order; each side's best round
is reported, in env-steps per second (vector steps × n_envs).

Inside ``PPO.learn``: ``PPO("MlpPolicy", VecMonitor(venv), n_steps=256, seed=0, device="cpu")``
(otherwise SB3's defaults: batch 64, 10 epochs, a 64-64 network) on n_envs = 8 for
``--ppo-steps`` steps, one torch thread. Timed: the whole ``learn``, the rollouts
(``collect_rollouts``: env steps plus the policy's forward passes) and the env steps alone (the
vec env's ``step_wait`` under the ``VecMonitor``). The mean return of the last (up to) 100
episodes shows whether the sides trained alike.

Prints a Markdown table per part and one JSON line with everything (``--json FILE`` writes it
there too). Environment: ``OPENBLAS_CORETYPE`` and ``OPENBLAS_L2_SIZE`` are removed, if set,
before numpy loads (they slow numpy on this machine); BLAS/OpenMP threads default to 1.
"""

import argparse
import json
import os
import platform
import sys
import time

for _var in ("OPENBLAS_CORETYPE", "OPENBLAS_L2_SIZE"):
    if _var in os.environ:
        del os.environ[_var]
for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import gymnasium as gym  # noqa: E402
import numpy as np  # noqa: E402
import stable_baselines3  # noqa: E402
import torch  # noqa: E402
from stable_baselines3 import PPO  # noqa: E402
from stable_baselines3.common.vec_env import DummyVecEnv, VecMonitor  # noqa: E402

import regulus  # noqa: E402
from regulus.sb3 import RegulusSb3VecEnv  # noqa: E402

SB3_SIDES = ("gym", "regulus-single", "regulus-native")
GYM_API_SIDES = ("gym-sync", "regulus-vector")
N_ENVS = (1, 8, 64)
CHUNK = 64


def make(side, n):
    """The vector env of one side with n copies."""
    if side == "gym":
        return DummyVecEnv([lambda: gym.make("Pendulum-v1") for _ in range(n)])
    if side == "regulus-single":
        return DummyVecEnv([lambda: gym.make("regulus/Pendulum-v1-v0") for _ in range(n)])
    if side == "regulus-native":
        return RegulusSb3VecEnv("Pendulum-v1", n)
    if side == "gym-sync":
        return gym.vector.SyncVectorEnv([lambda: gym.make("Pendulum-v1") for _ in range(n)])
    if side == "regulus-vector":
        return regulus.RegulusVectorEnv("Pendulum-v1", n)
    raise ValueError(side)


def raw_rate(side, n, min_s):
    """Env-steps/s of one side stepping random actions for at least min_s seconds."""
    venv = make(side, n)
    pool = np.random.default_rng(1).uniform(-2.0, 2.0, size=(CHUNK, n, 1)).astype(np.float32)
    if side in SB3_SIDES:
        venv.seed(0)
        venv.reset()
    else:
        venv.reset(seed=0)
    step = venv.step
    for a in pool[:8]:  # warm-up
        step(a)
    steps = 0
    t0 = time.perf_counter()
    while True:
        for a in pool:
            step(a)
        steps += CHUNK
        elapsed = time.perf_counter() - t0
        if elapsed >= min_s:
            return steps * n / elapsed


class Timed:
    """Wraps a method and sums the seconds spent in it."""

    def __init__(self, fn):
        self.fn, self.seconds = fn, 0.0

    def __call__(self, *args, **kwargs):
        t0 = time.perf_counter()
        try:
            return self.fn(*args, **kwargs)
        finally:
            self.seconds += time.perf_counter() - t0


def ppo_run(side, steps, n=8):
    """Seconds of PPO.learn on one side: total, rollouts, env steps."""
    inner = make(side, n)
    venv = VecMonitor(inner)
    model = PPO("MlpPolicy", venv, n_steps=256, seed=0, device="cpu")
    env_time = Timed(inner.step_wait)
    inner.step_wait = env_time  # VecMonitor.step_wait calls the inner one
    rollout_time = Timed(model.collect_rollouts)
    model.collect_rollouts = rollout_time
    t0 = time.perf_counter()
    model.learn(total_timesteps=steps)
    total = time.perf_counter() - t0
    returns = [e["r"] for e in model.ep_info_buffer]
    return {
        "seconds": total,
        "rollout_seconds": rollout_time.seconds,
        "env_seconds": env_time.seconds,
        "timesteps": model.num_timesteps,
        "mean_recent_return": float(np.mean(returns)) if returns else None,
    }


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--rounds", type=int, default=3)
    p.add_argument("--min-s", type=float, default=1.0)
    p.add_argument("--ppo-steps", type=int, default=16384)
    p.add_argument("--ppo-rounds", type=int, default=1)
    p.add_argument("--json", help="also write the JSON result to this file")
    args = p.parse_args()
    torch.set_num_threads(1)

    sides = SB3_SIDES + GYM_API_SIDES
    raw = {(s, n): 0.0 for s in sides for n in N_ENVS}
    for r in range(args.rounds):
        print(f"raw stepping, round {r + 1}/{args.rounds} ...", file=sys.stderr)
        order = sides[r % len(sides):] + sides[: r % len(sides)]
        for n in N_ENVS:
            for s in order:
                raw[s, n] = max(raw[s, n], raw_rate(s, n, args.min_s))

    ppo = {s: None for s in SB3_SIDES}
    for r in range(args.ppo_rounds):
        order = SB3_SIDES[r % 3:] + SB3_SIDES[: r % 3]
        for s in order:
            print(f"PPO.learn({args.ppo_steps}), {s}, round {r + 1}/{args.ppo_rounds} ...", file=sys.stderr)
            result = ppo_run(s, args.ppo_steps)
            if ppo[s] is None or result["seconds"] < ppo[s]["seconds"]:
                ppo[s] = result

    versions = {
        "python": platform.python_version(), "stable_baselines3": stable_baselines3.__version__,
        "torch": torch.__version__, "gymnasium": gym.__version__, "numpy": np.__version__,
        "torch_threads": torch.get_num_threads(),
    }
    print(f"\nstable-baselines3 {versions['stable_baselines3']}, torch {versions['torch']} (CPU, 1 thread), "
          f"gymnasium {versions['gymnasium']}, numpy {versions['numpy']}, Python {versions['python']}")
    print("\nRaw stepping, Pendulum-v1, random actions (env-steps/s, best of "
          f"{args.rounds} rounds of >= {args.min_s:g} s):\n")
    print("| n_envs | gym (DummyVecEnv) | regulus-single (DummyVecEnv) | regulus-native (adapter) "
          "| native / gym | native / single | gym-sync (SyncVectorEnv) | regulus-vector |")
    print("|---:|---:|---:|---:|---:|---:|---:|---:|")
    for n in N_ENVS:
        g, single, native = raw["gym", n], raw["regulus-single", n], raw["regulus-native", n]
        print(f"| {n} | {g:,.0f} | {single:,.0f} | {native:,.0f} | {native / g:.1f}x | {native / single:.1f}x "
              f"| {raw['gym-sync', n]:,.0f} | {raw['regulus-vector', n]:,.0f} |")
    print(f"\nPPO.learn({args.ppo_steps}), n_envs = 8, n_steps = 256, one torch thread (seconds; "
          f"best of {args.ppo_rounds}):\n")
    print("| side | learn s | steps/s | rollouts s | env steps s | ratio vs gym: learn | rollouts | env steps "
          "| mean return, last 100 episodes |")
    print("|---|---:|---:|---:|---:|---:|---:|---:|---:|")
    for s in SB3_SIDES:
        r, g = ppo[s], ppo["gym"]
        print(f"| {s} | {r['seconds']:.1f} | {r['timesteps'] / r['seconds']:,.0f} | {r['rollout_seconds']:.2f} "
              f"| {r['env_seconds']:.2f} | {g['seconds'] / r['seconds']:.2f}x "
              f"| {g['rollout_seconds'] / r['rollout_seconds']:.2f}x | {g['env_seconds'] / r['env_seconds']:.1f}x "
              f"| {r['mean_recent_return']:.2f} |")
    out = {
        "raw": {f"{s}/{n}": v for (s, n), v in raw.items()},
        "ppo": ppo,
        "versions": versions,
        "args": vars(args),
    }
    line = json.dumps(out)
    print(line)
    if args.json:
        with open(args.json, "w") as f:
            f.write(line + "\n")


if __name__ == "__main__":
    main()
