#!/usr/bin/env python3
"""Stable-Baselines3's A2C on Pendulum-v1 with the rl-baselines3-zoo hyperparameters, with or
without gSDE: what regulus's preset configs/Pendulum-v1.a2c.toml (with gSDE, as the zoo's;
`--set a2c.use_sde=false` without) is measured against.

    python tools/sb3_a2c_pendulum.py SEED [sde|nosde] [STEPS]     (defaults: nosde, 1000000)

The zoo's entry (hyperparams/a2c.yml, Pendulum-v1): 8 envs, VecNormalize (observations and
rewards, gamma 0.9), n_steps 8, gamma 0.9, gae_lambda 0.9, ent_coef 0, vf_coef 0.4,
max_grad_norm 0.5, normalize_advantage False, learning rate linear from 7e-4,
log_std_init -2, ortho_init False, use_sde True. One torch thread. After training, 10
deterministic episodes with the normalization statistics frozen; prints their mean ± std and
the training seconds.
"""

import sys
import time

import torch
from stable_baselines3 import A2C
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.evaluation import evaluate_policy
from stable_baselines3.common.vec_env import VecNormalize


def main():
    torch.set_num_threads(1)
    seed = int(sys.argv[1])
    sde = len(sys.argv) > 2 and sys.argv[2] == "sde"
    steps = int(sys.argv[3]) if len(sys.argv) > 3 else 1_000_000
    env = VecNormalize(make_vec_env("Pendulum-v1", n_envs=8, seed=seed), gamma=0.9)
    model = A2C(
        "MlpPolicy", env, n_steps=8, gamma=0.9, gae_lambda=0.9, ent_coef=0.0, vf_coef=0.4,
        max_grad_norm=0.5, use_sde=sde, normalize_advantage=False,
        learning_rate=lambda progress: 7e-4 * progress,
        policy_kwargs=dict(log_std_init=-2, ortho_init=False), seed=seed,
    )
    start = time.time()
    model.learn(steps)
    seconds = time.time() - start
    env.training = False
    env.norm_reward = False
    mean, std = evaluate_policy(model, env, n_eval_episodes=10, deterministic=True)
    print(f"seed {seed} sde {sde} steps {steps}: {mean:.1f} ± {std:.1f} in {seconds:.0f} s", flush=True)


if __name__ == "__main__":
    main()
