#!/usr/bin/env python3
"""Train Stable-Baselines3's or SBX's TD3, SAC or DQN with rl-baselines3-zoo's preset and time
it, one thread: the Python anchors of tools/bench_anchors.sh.

    python tools/bench_anchor.py --lib sb3|sbx --algo td3|sac|dqn [--seed 0] [--steps N]

The presets are regulus's configs/Pendulum-v1.td3.toml ([400, 300]), Pendulum-v1.sac.toml
([256, 256]) and CartPole-v1.dqn.toml ([256, 256]), with the same hyperparameters passed to
both libraries (SBX, the JAX port of SB3, takes SB3's arguments). One thread: torch's
``set_num_threads(1)`` for SB3; for SBX, XLA's CPU client on one thread
(``XLA_FLAGS=--xla_cpu_multi_thread_eigen=false intra_op_parallelism_threads=1``, set before
JAX loads). SBX's time includes its JIT compilation, which a user waits for too.

Prints one JSON line: lib, algo, seed, steps, seconds (``model.learn`` alone, wall clock),
cpu_seconds, mean_return over 10 deterministic episodes after training, and the versions.
"""

import argparse
import json
import os
import platform
import sys
import time

for _var in ("OPENBLAS_CORETYPE", "OPENBLAS_L2_SIZE"):
    os.environ.pop(_var, None)
for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")
os.environ["XLA_FLAGS"] = "--xla_cpu_multi_thread_eigen=false intra_op_parallelism_threads=1"

import gymnasium as gym  # noqa: E402
import numpy as np  # noqa: E402


def build(lib, algo, seed):
    if lib == "sb3":
        import stable_baselines3 as sb
        import torch

        torch.set_num_threads(1)
        versions = {"stable_baselines3": sb.__version__, "torch": torch.__version__}
    else:
        import jax
        import sbx as sb

        versions = {"sbx": getattr(sb, "__version__", "?"), "jax": jax.__version__}
    from stable_baselines3.common.noise import NormalActionNoise

    if algo == "td3":
        env = gym.make("Pendulum-v1")
        model = sb.TD3("MlpPolicy", env, learning_rate=1e-3, buffer_size=200_000, learning_starts=10_000,
                       gamma=0.98, train_freq=(1, "episode"), gradient_steps=-1,
                       action_noise=NormalActionNoise(mean=np.zeros(1), sigma=0.1 * np.ones(1)),
                       policy_kwargs=dict(net_arch=[400, 300]), seed=seed, verbose=0)
        return model, "Pendulum-v1", 20_000, versions
    if algo == "sac":
        env = gym.make("Pendulum-v1")
        model = sb.SAC("MlpPolicy", env, learning_rate=1e-3, policy_kwargs=dict(net_arch=[256, 256]), seed=seed,
                       verbose=0)
        return model, "Pendulum-v1", 20_000, versions
    env = gym.make("CartPole-v1")
    model = sb.DQN("MlpPolicy", env, learning_rate=2.3e-3, batch_size=64, buffer_size=100_000, learning_starts=1000,
                   gamma=0.99, target_update_interval=10, train_freq=256, gradient_steps=128,
                   exploration_fraction=0.16, exploration_final_eps=0.04,
                   policy_kwargs=dict(net_arch=[256, 256]), seed=seed, verbose=0)
    return model, "CartPole-v1", 50_000, versions


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--lib", choices=["sb3", "sbx"], required=True)
    parser.add_argument("--algo", choices=["td3", "sac", "dqn"], required=True)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--steps", type=int, default=None, help="default: the preset's")
    args = parser.parse_args(argv)
    model, env_id, steps, versions = build(args.lib, args.algo, args.seed)
    steps = args.steps or steps
    start, cpu = time.perf_counter(), time.process_time()
    model.learn(total_timesteps=steps)
    seconds, cpu_seconds = time.perf_counter() - start, time.process_time() - cpu
    env = gym.make(env_id)
    returns = []
    for episode in range(10):
        obs, _ = env.reset(seed=episode)
        total, done = 0.0, False
        while not done:
            action, _ = model.predict(obs, deterministic=True)
            obs, reward, terminated, truncated, _ = env.step(action)
            total += float(reward)
            done = terminated or truncated
        returns.append(total)
    print(json.dumps({"lib": args.lib, "algo": args.algo, "seed": args.seed, "steps": steps, "seconds": seconds,
                      "cpu_seconds": cpu_seconds, "mean_return": float(np.mean(returns)),
                      "python": platform.python_version(), **versions}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
