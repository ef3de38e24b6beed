#!/usr/bin/env python3
"""Golden values of Stable-Baselines3's reward normalization, for regulus's RewardScaler.

    python tools/make_vecnormalize_fixtures.py      (needs stable-baselines3 and gymnasium)

Two env copies whose rewards and episode ends follow fixed scripts run through
``VecNormalize(norm_obs=False, norm_reward=True, gamma=0.9)``; its ``step_wait`` gives the
scaled reward of every step. Writes tests/fixtures/vecnormalize/rewards.json: gamma, the
raw rewards and done flags per step (one value per copy), and the scaled rewards.
"""

import gymnasium as gym
import numpy as np
from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

from fixture_files import dump

GAMMA = 0.9
# Per copy: the reward of each step and whether the episode ends there.
SCRIPTS = [
    ([1.0, -2.0, 0.5, 3.0, -1.0, 0.25, 2.0, -0.5, 1.5, 0.0, -3.0, 4.0],
     [False, False, True, False, False, False, True, False, False, True, False, False]),
    ([-0.5, 0.75, -1.25, 2.5, 0.0, -4.0, 1.0, 1.0, -2.0, 0.5, 6.0, -1.0],
     [False, True, False, False, True, False, False, False, True, False, False, True]),
]


class Scripted(gym.Env):
    observation_space = gym.spaces.Box(-1.0, 1.0, (1,), np.float32)
    action_space = gym.spaces.Discrete(2)

    def __init__(self, rewards, dones):
        self.rewards, self.dones, self.t = rewards, dones, 0

    def reset(self, seed=None, options=None):
        return np.zeros(1, np.float32), {}

    def step(self, action):
        r, d = self.rewards[self.t], self.dones[self.t]
        self.t += 1
        return np.zeros(1, np.float32), r, d, False, {}


def main():
    venv = DummyVecEnv([lambda s=s: Scripted(*s) for s in SCRIPTS])
    norm = VecNormalize(venv, norm_obs=False, norm_reward=True, gamma=GAMMA)
    norm.reset()
    steps = len(SCRIPTS[0][0])
    scaled = []
    for _ in range(steps):
        norm.step_async(np.zeros(2, dtype=np.int64))
        _, rewards, _, _ = norm.step_wait()
        scaled.append([float(r) for r in rewards])
    dump("vecnormalize", "rewards.json", {
        "gamma": GAMMA,
        "raw": [[SCRIPTS[e][0][t] for e in range(2)] for t in range(steps)],
        "dones": [[SCRIPTS[e][1][t] for e in range(2)] for t in range(steps)],
        "scaled": scaled,
    })


if __name__ == "__main__":
    main()
