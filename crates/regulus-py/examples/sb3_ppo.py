"""Stable-Baselines3's PPO on a regulus env, stepped in Rust by the native vector env.

    python sb3_ppo.py [--steps N]      (needs: pip install stable-baselines3)
"""
import argparse

import gymnasium as gym
from stable_baselines3 import PPO
from stable_baselines3.common.evaluation import evaluate_policy
from stable_baselines3.common.monitor import Monitor
from stable_baselines3.common.vec_env import VecMonitor

import regulus  # noqa: F401  (registers regulus/<id>-v0 with Gymnasium)
from regulus.sb3 import RegulusSb3VecEnv

parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
parser.add_argument("--steps", type=int, default=100_000)
args = parser.parse_args()

venv = VecMonitor(RegulusSb3VecEnv("pendulum-balance", num_envs=8))   # 8 copies, one Rust call a step
model = PPO("MlpPolicy", venv, n_steps=256, seed=0, device="cpu").learn(args.steps)
mean, std = evaluate_policy(model, Monitor(gym.make("regulus/pendulum-balance-v0")), n_eval_episodes=10)
print(f"SB3 PPO on pendulum-balance after {args.steps} steps: mean return {mean:.2f} ± {std:.2f}")
