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

Environment: ``OPENBLAS_CORETYPE``/``OPENBLAS_L2_SIZE`` are dropped and BLAS/OpenMP thread
counts default to 1 (tools/sb3_timing.py, which also does the timing and the evaluation).
"""

import argparse
import sys

import sb3_timing  # first: it sets the thread environment before numpy loads
import gymnasium as gym  # noqa: E402
from stable_baselines3 import DQN  # noqa: E402

ENV_ID = "CartPole-v1"


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--steps", type=int, default=50_000)
    parser.add_argument("--episodes", type=int, default=10)
    args = parser.parse_args(argv)

    def build_model():
        return DQN(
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

    record = {"seed": args.seed, "steps": args.steps}
    sb3_timing.time_and_evaluate(ENV_ID, build_model, args.steps, args.episodes, record)
    return 0


if __name__ == "__main__":
    sys.exit(main())
