#!/usr/bin/env python3
"""Train Stable-Baselines3's TD3 on Pendulum-v1 for 20,000 steps and time it.

    python tools/bench_td3_sb3.py [--seed 0] [--steps 20000] [--net 400,300] [--episodes 10]

The counterpart of ``regulus train --env Pendulum-v1 --agent td3`` with its preset
``configs/Pendulum-v1.td3.toml`` (rl-baselines3-zoo's tuned TD3 hyperparameters for
Pendulum-v1): gamma 0.98, buffer 200,000, learning_starts 10,000, Gaussian action noise
sigma 0.1, train_freq (1, "episode") with gradient_steps -1 (one update per collected step,
run at the end of each 200-step episode), learning rate 1e-3, net_arch ``--net`` for actor and
critics; everything else is SB3's TD3 default (batch 256, tau 0.005, policy_delay 2,
target_policy_noise 0.2, target_noise_clip 0.5, two critics). The model runs on the CPU on one
thread (``torch.set_num_threads(1)``), like regulus.

Timed: ``model.learn(steps)`` alone, in wall-clock seconds (``time.perf_counter``) and CPU
seconds, user + system (``time.process_time``). After training, ``evaluate_policy`` runs
``--episodes`` deterministic episodes on a fresh ``Pendulum-v1`` (in a ``Monitor``, seeded
with 0).

Prints one JSON line: seed, steps, net, seconds, cpu_seconds, build_seconds, mean_return,
std_return, returns, threads, and the versions of Python, torch, stable-baselines3, gymnasium
and numpy. ``OPENBLAS_CORETYPE``/``OPENBLAS_L2_SIZE`` are dropped and BLAS/OpenMP thread
counts default to 1, as in tools/bench_dqn_sb3.py.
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
from stable_baselines3 import TD3  # noqa: E402
from stable_baselines3.common.evaluation import evaluate_policy  # noqa: E402
from stable_baselines3.common.monitor import Monitor  # noqa: E402
from stable_baselines3.common.noise import NormalActionNoise  # noqa: E402
from stable_baselines3.common.vec_env import DummyVecEnv  # noqa: E402

ENV_ID = "Pendulum-v1"


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--steps", type=int, default=20_000)
    parser.add_argument("--net", default="400,300", help="hidden widths, comma-separated")
    parser.add_argument("--episodes", type=int, default=10)
    args = parser.parse_args(argv)
    net = [int(w) for w in args.net.split(",")]

    torch.set_num_threads(1)
    try:
        torch.set_num_interop_threads(1)
    except RuntimeError:  # already set (only possible before any parallel work)
        pass

    start = time.perf_counter()
    env = gym.make(ENV_ID)
    n_actions = env.action_space.shape[0]
    model = TD3(
        "MlpPolicy",
        env,
        learning_rate=1e-3,
        buffer_size=200_000,
        learning_starts=10_000,
        gamma=0.98,
        train_freq=(1, "episode"),
        gradient_steps=-1,
        action_noise=NormalActionNoise(mean=np.zeros(n_actions), sigma=0.1 * np.ones(n_actions)),
        policy_kwargs=dict(net_arch=net),
        seed=args.seed,
        device="cpu",
        verbose=0,
    )
    build_seconds = time.perf_counter() - start

    start, cpu_start = time.perf_counter(), time.process_time()
    model.learn(total_timesteps=args.steps)
    seconds = time.perf_counter() - start
    cpu_seconds = time.process_time() - cpu_start

    eval_env = DummyVecEnv([lambda: Monitor(gym.make(ENV_ID))])
    eval_env.seed(0)
    returns, _lengths = evaluate_policy(
        model, eval_env, n_eval_episodes=args.episodes, deterministic=True, return_episode_rewards=True
    )
    returns = [float(r) for r in returns]
    print(
        json.dumps(
            {
                "seed": args.seed,
                "steps": args.steps,
                "net": net,
                "seconds": seconds,
                "cpu_seconds": cpu_seconds,
                "build_seconds": build_seconds,
                "mean_return": float(np.mean(returns)),
                "std_return": float(np.std(returns)),
                "returns": returns,
                "threads": torch.get_num_threads(),
                "python": platform.python_version(),
                "torch": torch.__version__,
                "stable_baselines3": stable_baselines3.__version__,
                "gymnasium": gym.__version__,
                "numpy": np.__version__,
            }
        )
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
