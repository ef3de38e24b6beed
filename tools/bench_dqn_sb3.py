#!/usr/bin/env python3
"""Train Stable-Baselines3's DQN on CartPole-v1 for 50,000 steps and time it.

    python tools/bench_dqn_sb3.py [--seed 0] [--steps 50000] [--episodes 10]

The counterpart of ``regulus train --env CartPole-v1 --agent dqn`` with its preset
``configs/CartPole-v1.dqn.toml`` (rl-baselines3-zoo's tuned DQN hyperparameters for
CartPole-v1): the same hyperparameters are passed to ``stable_baselines3.DQN`` below; what the
preset sets and SB3 has as its default (``exploration_initial_eps=1.0``, ``tau=1.0``,
``max_grad_norm=10``, Huber / smooth-L1 loss, Adam) is left at SB3's default. The model runs
on the CPU on one thread (``torch.set_num_threads(1)``), like regulus.

Timed: ``model.learn(steps)`` alone, in wall-clock seconds (``time.perf_counter``) and CPU
seconds, user + system (``time.process_time``). Building the model and the final evaluation
are not in it; SB3 does no periodic evaluation here, so the regulus side is run with
``--set loop.eval_every=0``. After training, ``evaluate_policy`` runs ``--episodes``
deterministic episodes on a fresh ``CartPole-v1`` (in a ``Monitor``, seeded with 0).

Prints one JSON line: seed, steps, seconds, cpu_seconds, build_seconds, mean_return,
std_return, returns, threads, and the versions of Python, torch, stable-baselines3, gymnasium
and numpy.

Environment: on this machine ``OPENBLAS_CORETYPE`` and ``OPENBLAS_L2_SIZE``, when set, make
numpy markedly slower, so this script removes them from its own environment, only if they are
set, before numpy is imported. OpenMP/BLAS thread counts default to 1.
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
from stable_baselines3 import DQN  # noqa: E402
from stable_baselines3.common.evaluation import evaluate_policy  # noqa: E402
from stable_baselines3.common.monitor import Monitor  # noqa: E402
from stable_baselines3.common.vec_env import DummyVecEnv  # noqa: E402

ENV_ID = "CartPole-v1"


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--steps", type=int, default=50_000)
    parser.add_argument("--episodes", type=int, default=10)
    args = parser.parse_args(argv)

    torch.set_num_threads(1)
    try:
        torch.set_num_interop_threads(1)
    except RuntimeError:  # already set (only possible before any parallel work)
        pass

    start = time.perf_counter()
    model = DQN(
        "MlpPolicy",
        gym.make(ENV_ID),
        learning_rate=2.3e-3,
        batch_size=64,
        buffer_size=100_000,
        learning_starts=1000,
        gamma=0.99,
        target_update_interval=10,
        train_freq=256,
        gradient_steps=128,
        exploration_fraction=0.16,
        exploration_final_eps=0.04,
        policy_kwargs=dict(net_arch=[256, 256]),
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
        model,
        eval_env,
        n_eval_episodes=args.episodes,
        deterministic=True,
        return_episode_rewards=True,
    )
    returns = [float(r) for r in returns]
    print(
        json.dumps(
            {
                "seed": args.seed,
                "steps": args.steps,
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
