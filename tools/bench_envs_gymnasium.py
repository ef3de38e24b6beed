#!/usr/bin/env python3
"""Time Gymnasium's CartPole-v1 and Pendulum-v1, single process, in steps per second.

    python tools/bench_envs_gymnasium.py [--steps 100000] [--repeat 5] [--json] [ENV_ID ...]

Each env is made with ``gymnasium.make`` (so with the wrappers users get: TimeLimit,
OrderEnforcing, PassiveEnvChecker) and, separately, as its ``.unwrapped`` raw env (no time
limit, so only termination ends a CartPole episode and Pendulum runs on unreset). It is reset
with seed 0 and stepped through a fixed sequence of 4096 random actions drawn once, before
timing, from ``numpy.random.default_rng(1)`` (uniform over the action space, Pendulum's as
float32 arrays of shape (1,), CartPole's as Python ints); it is reset whenever an episode ends
(``terminated or truncated``). Each repeat times ``--steps`` steps with
``time.perf_counter``; the best repeat is reported. This is the counterpart of
``crates/regulus/examples/env_throughput.rs``; ``tools/bench_envs.sh`` runs both.

Environment: on this machine ``OPENBLAS_CORETYPE`` and ``OPENBLAS_L2_SIZE``, when set, make
numpy markedly slower, so this script removes them from its own environment, only if they are
set, before numpy is imported (OpenBLAS reads them when it loads). numpy is also held to one
BLAS thread, like the single-threaded Rust side.
"""

import argparse
import json
import os
import sys
import time

for _var in ("OPENBLAS_CORETYPE", "OPENBLAS_L2_SIZE"):
    if _var in os.environ:
        del os.environ[_var]
for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import gymnasium as gym  # noqa: E402
import numpy as np  # noqa: E402

ACTIONS = 4096
IDS = ("CartPole-v1", "Pendulum-v1")


def actions_for(env):
    rng = np.random.default_rng(1)
    space = env.action_space
    if isinstance(space, gym.spaces.Discrete):
        return [int(a) for a in rng.integers(0, space.n, size=ACTIONS)]
    low, high = space.low.astype(np.float64), space.high.astype(np.float64)
    draws = rng.uniform(low, high, size=(ACTIONS,) + space.shape).astype(space.dtype)
    return [np.array(a, dtype=space.dtype) for a in draws]


def time_env(env, steps, repeat):
    actions = actions_for(env)
    env.reset(seed=0)
    rates = []
    k = 0
    for _ in range(repeat):
        step, reset = env.step, env.reset
        t0 = time.perf_counter()
        for _ in range(steps):
            _, _, terminated, truncated, _ = step(actions[k])
            if terminated or truncated:
                reset()
            k = (k + 1) % ACTIONS
        rates.append(steps / (time.perf_counter() - t0))
    rates.sort()
    return {"steps_per_s": rates[-1], "median_steps_per_s": rates[len(rates) // 2]}


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("ids", nargs="*", default=list(IDS))
    ap.add_argument("--steps", type=int, default=100_000, help="steps per repeat")
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--json", action="store_true", help="print one JSON object")
    args = ap.parse_args()
    out = {"gymnasium": gym.__version__, "numpy": np.__version__,
           "python": sys.version.split()[0], "steps": args.steps, "repeat": args.repeat, "envs": {}}
    for env_id in args.ids:
        wrapped = gym.make(env_id)
        raw = gym.make(env_id).unwrapped
        out["envs"][env_id] = {
            "make": time_env(wrapped, args.steps, args.repeat),
            "unwrapped": time_env(raw, args.steps, args.repeat),
        }
        wrapped.close()
        raw.close()
    if args.json:
        print(json.dumps(out))
        return
    print(f"Gymnasium {out['gymnasium']}, numpy {out['numpy']}, Python {out['python']}")
    print(f"{'env':<14} {'gym.make best':>14} {'median':>10} {'unwrapped best':>15} {'median':>10}")
    for env_id, r in out["envs"].items():
        m, u = r["make"], r["unwrapped"]
        print(f"{env_id:<14} {m['steps_per_s']:>14,.0f} {m['median_steps_per_s']:>10,.0f}"
              f" {u['steps_per_s']:>15,.0f} {u['median_steps_per_s']:>10,.0f}")
    print("steps/s, best and median of the repeats")


if __name__ == "__main__":
    main()
