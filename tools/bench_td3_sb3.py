#!/usr/bin/env python3
"""Train Stable-Baselines3's TD3 on Pendulum-v1 for 20,000 steps and time it.

    python tools/bench_td3_sb3.py [--seed 0] [--steps 20000] [--net 400,300] [--episodes 10]
                                  [--learning-starts 10000] [--threads 1]

The counterpart of ``regulus train --env Pendulum-v1 --agent td3`` with its preset
``configs/Pendulum-v1.td3.toml`` (rl-baselines3-zoo's tuned TD3 hyperparameters for
Pendulum-v1): gamma 0.98, buffer 200,000, learning_starts 10,000, Gaussian action noise
sigma 0.1, train_freq (1, "episode") with gradient_steps -1 (one update per collected step,
run at the end of each 200-step episode), learning rate 1e-3, net_arch ``--net`` for actor and
critics; everything else is SB3's TD3 default (batch 256, tau 0.005, policy_delay 2,
target_policy_noise 0.2, target_noise_clip 0.5, two critics). The model runs on the CPU on one
thread (``torch.set_num_threads(1)``), like regulus, or on ``--threads`` (torch's intra-op
threads, for the side-by-side with ``loop.threads``).

Timed: ``model.learn(steps)`` alone, in wall-clock seconds (``time.perf_counter``) and CPU
seconds, user + system (``time.process_time``). After training, ``evaluate_policy`` runs
``--episodes`` deterministic episodes on a fresh ``Pendulum-v1`` (in a ``Monitor``, seeded
with 0).

Prints one JSON line: seed, steps, net, seconds, cpu_seconds, build_seconds, mean_return,
std_return, returns, threads, and the versions of Python, torch, stable-baselines3, gymnasium
and numpy. ``OPENBLAS_CORETYPE``/``OPENBLAS_L2_SIZE`` are dropped and BLAS/OpenMP thread
counts default to 1 (tools/sb3_timing.py, which also does the timing and the evaluation).
"""

import argparse
import sys

import sb3_timing  # first: it sets the thread environment before numpy loads
import gymnasium as gym  # noqa: E402
from stable_baselines3 import TD3  # noqa: E402
from stable_baselines3.common.noise import NormalActionNoise  # noqa: E402
import numpy as np  # noqa: E402

ENV_ID = "Pendulum-v1"


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--steps", type=int, default=20_000)
    parser.add_argument("--net", default="400,300", help="hidden widths, comma-separated")
    parser.add_argument("--episodes", type=int, default=10)
    parser.add_argument("--learning-starts", type=int, default=10_000)
    parser.add_argument("--threads", type=int, default=1)
    args = parser.parse_args(argv)
    net = [int(w) for w in args.net.split(",")]

    def build_model():
        env = gym.make(ENV_ID)
        n_actions = env.action_space.shape[0]
        return TD3(
            "MlpPolicy",
            env,
            learning_rate=1e-3,
            buffer_size=200_000,
            learning_starts=args.learning_starts,
            gamma=0.98,
            train_freq=(1, "episode"),
            gradient_steps=-1,
            action_noise=NormalActionNoise(mean=np.zeros(n_actions), sigma=0.1 * np.ones(n_actions)),
            policy_kwargs=dict(net_arch=net),
            seed=args.seed,
            device="cpu",
            verbose=0,
        )

    record = {"seed": args.seed, "steps": args.steps, "net": net}
    sb3_timing.time_and_evaluate(ENV_ID, build_model, args.steps, args.episodes, record, args.threads)
    return 0


if __name__ == "__main__":
    sys.exit(main())
