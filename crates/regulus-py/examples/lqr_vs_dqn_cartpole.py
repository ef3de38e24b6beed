"""The LQR against DQN on the thesis's cart-pole balance task, scored on the same episodes.

    python lqr_vs_dqn_cartpole.py [RUN_DIR] [--steps N]

DQN acts on 29 force levels (the preset configs/cartpole-balance.dqn.toml, 60,000 steps);
the LQR is designed from the plant's linearization and the env's own quadratic cost.
"""
import argparse

import numpy as np
import regulus

parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
parser.add_argument("run_dir", nargs="?", default="runs/cartpole-balance-dqn")
parser.add_argument("--steps", type=int, default=None, help="DQN's training steps (default: the preset's)")
parser.add_argument("--episodes", type=int, default=10)
args = parser.parse_args()

env_id = "cartpole-balance"
run = regulus.train(env_id, "dqn", args.run_dir, steps=args.steps, quiet=False, eval_episodes=0)
dqn = regulus.evaluate(run["run_dir"], episodes=args.episodes)

# Episode k of both starts from the reset seeded k.
lqr = [regulus.simulate(env_id, "lqr", seed=k)["reward"].sum() for k in range(args.episodes)]
print(f"{env_id}, {args.episodes} episodes from the same initial states:")
print(f"  LQR  mean return {np.mean(lqr):9.2f} ± {np.std(lqr):.2f}")
print(f"  DQN  mean return {dqn['mean_return']:9.2f} ± {dqn['std_return']:.2f} "
      f"after {run['steps']} steps ({run['seconds']:.0f} s)")
